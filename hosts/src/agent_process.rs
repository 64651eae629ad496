//! A vehicle's process as every host starts it: the `swarm agent` command line, and a child
//! that dies with its parent. The launcher of a single-machine run starts its vehicles the same
//! way (it is that run's one host).

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Command;

/// What every vehicle process of one domain is started with.
#[derive(Debug, Clone, Copy)]
pub struct AgentLaunch<'a> {
    /// The `swarm` binary.
    pub exe: &'a Path,
    /// The domain's run id.
    pub run: &'a str,
    /// The domain's iceoryx2 root.
    pub root: &'a str,
    /// Vehicles in the whole run.
    pub agents: u32,
    /// The scenario's radio-cell density limit.
    pub cell_capacity: u32,
    /// `lockstep` or `wall`.
    pub clock: &'a str,
}

impl AgentLaunch<'_> {
    /// The command of vehicle `id`'s process (stdio and the parent's death left to the caller).
    pub fn command(&self, id: u32) -> Command {
        let mut cmd = Command::new(self.exe);
        cmd.arg("agent")
            .args(["--run", self.run, "--root", self.root])
            .args(["--id", &id.to_string(), "--agents", &self.agents.to_string()])
            .args([
                "--cell-capacity",
                &self.cell_capacity.to_string(),
                "--clock",
                self.clock,
            ]);
        cmd
    }
}

/// Makes `cmd`'s process get SIGTERM when its parent dies (`PR_SET_PDEATHSIG`): no orphans if
/// the launcher or a host's daemon is killed.
pub fn die_with_parent(cmd: &mut Command) {
    // Safety: prctl only sets a flag of the calling (child) process, async-signal-safe.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            Ok(())
        });
    }
}

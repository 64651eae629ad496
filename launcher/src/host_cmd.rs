//! `swarm host`: the daemon of one machine in a run across hosts (docs/SCALING.md). The work
//! is `hosts::daemon`; this parses its flags and names its certificates.

use std::path::PathBuf;

use clap::Args;

use crate::outcome::CliError;

/// Flags of `swarm host`.
#[derive(Debug, Clone, Args)]
pub struct HostFlags {
    /// This host's name in runs (letters, digits, '-'); `swarm run --hosts NAME=ENDPOINT`
    /// names it the same.
    #[arg(long)]
    pub name: String,
    /// Where to listen: tcp/127.0.0.1:PORT on loopback, quic/ADDRESS:PORT between machines.
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: String,
    /// The run's certificates (ca.pem, NAME.pem, NAME.key; scripts/study/make_certs.sh): QUIC (TLS 1.3)
    /// with mutual authentication, and only peers of this CA.
    #[arg(long, value_name = "DIR")]
    pub certs: Option<PathBuf>,
}

/// Serves runs until SIGINT or SIGTERM.
pub fn run(flags: &HostFlags) -> Result<(), CliError> {
    if !hosts::daemon::is_valid_host_name(&flags.name) {
        return Err(CliError::bad_input(format!(
            "--name {}: a host name is 1 to 32 letters, digits or '-'",
            flags.name
        )));
    }
    let security = flags
        .certs
        .as_deref()
        .map(|dir| hosts::session::LinkSecurity::in_dir(dir, &flags.name))
        .transpose()
        .map_err(|e| CliError::bad_input(format!("--certs: {e}")))?;
    let listen = hosts::session::check_endpoint(&flags.listen, security.is_some())
        .map_err(|e| CliError::bad_input(format!("--listen: {e}")))?;
    let options = hosts::daemon::HostOptions {
        name: flags.name.clone(),
        listen,
        security,
        exe: std::env::current_exe().map_err(|e| CliError {
            message: format!("cannot find the swarm binary: {e}"),
            code: 1,
        })?,
    };
    let stop = crate::process_cmds::stop_flag()?;
    hosts::daemon::serve(&options, &stop).map_err(|message| CliError { message, code: 1 })
}

//! The fault schedule of a run: `--kill ID@T`, `--kill-random K`, and `swarm kill ID`.

use std::path::PathBuf;

/// One scheduled kill.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kill {
    /// Vehicle id.
    pub id: u32,
    /// Simulated time (s).
    pub at_s: f64,
}

impl std::fmt::Display for Kill {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}@{}", self.id, self.at_s)
    }
}

/// Parses `ID@T`.
pub fn parse_kill(text: &str) -> Result<Kill, String> {
    let (id, at) = text
        .split_once('@')
        .ok_or_else(|| format!("'{text}' is not ID@T (e.g. 3@20)"))?;
    let id = id
        .trim()
        .parse::<u32>()
        .map_err(|_| format!("'{text}': '{id}' is not a vehicle id"))?;
    let at_s = at
        .trim()
        .parse::<f64>()
        .map_err(|_| format!("'{text}': '{at}' is not a time in seconds"))?;
    if !(at_s.is_finite() && at_s >= 0.0) {
        return Err(format!("'{text}': the time must be a number of seconds ≥ 0"));
    }
    Ok(Kill { id, at_s })
}

/// The most kills that may fall due at one tick. A killed vehicle's last broadcast is still
/// unread on its cell, and in lockstep a subscriber keeps room for this many publishers that
/// left with broadcasts unread (`config::ipc::RunLimits::for_run`): past it iceoryx2 would drop
/// them unseen.
pub const MAX_KILLS_AT_ONE_TICK: usize = config::ipc::EXTRA_PARTICIPANTS;

/// Checks a schedule against the scenario: existing ids, each killed once, inside the mission,
/// at most [`MAX_KILLS_AT_ONE_TICK`] due at one tick of `tick_s`.
pub fn check_kills(kills: &[Kill], vehicles: u32, time_limit_s: f64, tick_s: f64) -> Result<(), String> {
    for (k, kill) in kills.iter().enumerate() {
        if kill.id >= vehicles {
            return Err(format!(
                "--kill {kill}: vehicle {} does not exist (the scenario has {vehicles})",
                kill.id
            ));
        }
        if kill.at_s >= time_limit_s {
            return Err(format!(
                "--kill {kill}: {} s is not before the time limit {time_limit_s} s",
                kill.at_s
            ));
        }
        if kills[..k].iter().any(|o| o.id == kill.id) {
            return Err(format!("--kill {kill}: vehicle {} is killed twice", kill.id));
        }
    }
    if kills.len() as u32 >= vehicles {
        return Err(format!(
            "--kill: {} kills leave no vehicle of {vehicles}",
            kills.len()
        ));
    }
    // The world applies a kill at the first tick whose start is at or after its time.
    let mut ticks: Vec<u64> = kills
        .iter()
        .map(|k| (k.at_s / tick_s - 1e-9).ceil().max(0.0) as u64)
        .collect();
    ticks.sort_unstable();
    if let Some(same) = ticks
        .chunk_by(|a, b| a == b)
        .find(|t| t.len() > MAX_KILLS_AT_ONE_TICK)
    {
        return Err(format!(
            "--kill: {} vehicles are killed at {:.3} s, more than {MAX_KILLS_AT_ONE_TICK} at one tick",
            same.len(),
            same[0] as f64 * tick_s
        ));
    }
    Ok(())
}

/// Checks restarts: existing ids, inside the mission.
pub fn check_restarts(restarts: &[Kill], vehicles: u32, time_limit_s: f64) -> Result<(), String> {
    for r in restarts {
        if r.id >= vehicles {
            return Err(format!(
                "--restart {r}: vehicle {} does not exist (the scenario has {vehicles})",
                r.id
            ));
        }
        if r.at_s >= time_limit_s {
            return Err(format!(
                "--restart {r}: {} s is not before the time limit {time_limit_s} s",
                r.at_s
            ));
        }
    }
    Ok(())
}

/// `count` distinct vehicles killed at times in [10 %, 40 %] of the time limit, drawn from `seed`.
pub fn random_kills(count: u32, vehicles: u32, time_limit_s: f64, seed: u64) -> Result<Vec<Kill>, String> {
    if count >= vehicles {
        return Err(format!(
            "--kill-random {count}: must leave at least one of {vehicles} vehicles"
        ));
    }
    let mut state = seed ^ 0x6b69_6c6c_7261_6e64;
    let mut next = move || {
        // SplitMix64: small, seedable, and the same everywhere.
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut ids: Vec<u32> = (0..vehicles).collect();
    for i in (1..ids.len()).rev() {
        let j = (next() % (i as u64 + 1)) as usize;
        ids.swap(i, j);
    }
    let mut kills: Vec<Kill> = ids[..count as usize]
        .iter()
        .map(|&id| {
            let u = (next() >> 11) as f64 / (1u64 << 53) as f64;
            // Whole tenths of a second keep the schedule readable in events.csv.
            Kill {
                id,
                at_s: ((0.1 + 0.3 * u) * time_limit_s * 10.0).round() / 10.0,
            }
        })
        .collect();
    kills.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
    Ok(kills)
}

/// The iceoryx2 roots of runs on this machine: [`config::ipc::run_root`].
pub fn run_roots() -> Vec<(String, PathBuf)> {
    let base = config::ipc::roots_dir();
    let mut runs: Vec<(String, PathBuf)> = std::fs::read_dir(&base)
        .map(|d| {
            d.flatten()
                .map(|e| (e.file_name().to_string_lossy().into_owned(), e.path()))
                .collect()
        })
        .unwrap_or_default();
    runs.sort();
    runs
}

/// The launcher's pid encoded in a run id `r<pid>-<n>`.
pub fn launcher_pid(run: &str) -> Option<i32> {
    run.strip_prefix('r')?.split('-').next()?.parse().ok()
}

/// Whether process `pid` exists.
pub fn process_alive(pid: i32) -> bool {
    // Safety: signal 0 only checks that the process exists.
    unsafe { libc::kill(pid, 0) == 0 }
}

/// Removes the shared memory and iceoryx2 roots of runs whose launcher is gone; returns
/// (runs, shared-memory files) removed. Live runs are never touched.
pub fn clean_stale_runs() -> (usize, usize) {
    let mut runs: Vec<String> = run_roots().into_iter().map(|(run, _)| run).collect();
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if let Some(run) = name.strip_prefix("us_").and_then(|r| r.split('_').next())
                && launcher_pid(run).is_some()
            {
                runs.push(run.to_string());
            }
        }
    }
    runs.sort();
    runs.dedup();
    let (mut cleaned_runs, mut files) = (0, 0);
    for run in runs {
        let Some(pid) = launcher_pid(&run) else { continue };
        if process_alive(pid) {
            continue;
        }
        let root = config::ipc::run_root(&run);
        match config::ipc::remove_run_files(&run, &root) {
            Ok(n) => {
                cleaned_runs += 1;
                files += n;
            }
            Err(e) => tracing::warn!("could not clean stale run {run}: {e}"),
        }
    }
    (cleaned_runs, files)
}

/// The id and iceoryx2 root (ending in '/') of a live run: the only one, or `run`.
pub fn find_live_run(run: Option<&str>) -> Result<(String, String), String> {
    let live: Vec<(String, PathBuf)> = run_roots()
        .into_iter()
        .filter(|(r, _)| launcher_pid(r).is_some_and(process_alive))
        .collect();
    let (run, root) = match run {
        Some(r) => live
            .iter()
            .find(|(name, _)| name == r)
            .cloned()
            .ok_or_else(|| format!("--run {r}: no live run of that id"))?,
        None => match live.as_slice() {
            [one] => one.clone(),
            [] => return Err("no live run on this machine".into()),
            many => {
                let ids: Vec<&str> = many.iter().map(|(r, _)| r.as_str()).collect();
                return Err(format!(
                    "{} live runs ({}): name one with --run",
                    many.len(),
                    ids.join(", ")
                ));
            }
        },
    };
    Ok((run, format!("{}/", root.display())))
}

/// `swarm kill ID`: SIGKILL to agent `id` of a live run (the only one, or `run`).
pub fn kill_agent(id: u32, run: Option<&str>) -> Result<String, String> {
    let (run, root) = find_live_run(run)?;
    let config = config::ipc::run_config(&run, &root, config::ipc::RunLimits::for_agents(1))
        .map_err(|e| e.to_string())?;
    let nodes = plumbing::transport::list_agent_nodes(&config, false).map_err(|e| e.to_string())?;
    let node = nodes
        .iter()
        .find(|n| n.id == id && n.alive)
        .ok_or_else(|| format!("run {run} has no live agent {id}"))?;
    // Safety: sends a signal to the process iceoryx2 registered for this agent's node.
    if unsafe { libc::kill(node.pid, libc::SIGKILL) } != 0 {
        return Err(format!(
            "cannot kill agent {id} (pid {}): {}",
            node.pid,
            std::io::Error::last_os_error()
        ));
    }
    Ok(format!("killed agent {id} (pid {}) of run {run}", node.pid))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kill_specs_parse_and_bad_ones_say_why() {
        assert_eq!(parse_kill("3@20").unwrap(), Kill { id: 3, at_s: 20.0 });
        assert_eq!(parse_kill("12@2.5").unwrap(), Kill { id: 12, at_s: 2.5 });
        assert!(parse_kill("3").unwrap_err().contains("ID@T"));
        assert!(parse_kill("x@3").unwrap_err().contains("vehicle id"));
        assert!(parse_kill("3@-1").unwrap_err().contains("≥ 0"));
        assert!(check_kills(&[Kill { id: 16, at_s: 1.0 }], 16, 150.0, 0.02).is_err());
        assert!(
            check_kills(
                &[Kill { id: 1, at_s: 1.0 }, Kill { id: 1, at_s: 2.0 }],
                16,
                150.0,
                0.02
            )
            .is_err()
        );
        assert!(check_kills(&[Kill { id: 1, at_s: 150.0 }], 16, 150.0, 0.02).is_err());
        // Sixteen at one tick are allowed, seventeen are not; 20.005 s falls due with 20.01 s.
        let at = |n: u32, at_s: f64| (0..n).map(|id| Kill { id, at_s }).collect::<Vec<_>>();
        assert!(check_kills(&at(16, 20.0), 32, 150.0, 0.02).is_ok());
        let mut seventeen = at(16, 20.01);
        seventeen.push(Kill { id: 20, at_s: 20.005 });
        assert_eq!(
            check_kills(&seventeen, 32, 150.0, 0.02).unwrap_err(),
            "--kill: 17 vehicles are killed at 20.020 s, more than 16 at one tick"
        );
        let mut apart = at(16, 20.0);
        apart.push(Kill { id: 20, at_s: 20.03 });
        assert!(check_kills(&apart, 32, 150.0, 0.02).is_ok());
    }

    #[test]
    fn random_kills_are_distinct_seeded_and_inside_the_window() {
        let a = random_kills(4, 16, 150.0, 7).unwrap();
        assert_eq!(a, random_kills(4, 16, 150.0, 7).unwrap());
        assert_ne!(a, random_kills(4, 16, 150.0, 8).unwrap());
        let mut ids: Vec<u32> = a.iter().map(|k| k.id).collect();
        ids.dedup();
        assert_eq!(ids.len(), 4);
        assert!(a.iter().all(|k| (15.0..=60.0).contains(&k.at_s)));
        assert!(random_kills(16, 16, 150.0, 1).is_err());
    }

    #[test]
    fn run_ids_carry_the_launcher_pid() {
        assert_eq!(launcher_pid("r1234-5678"), Some(1234));
        assert_eq!(launcher_pid("wire-1"), None);
    }
}

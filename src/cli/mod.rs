//! The command line: one file per subcommand.

pub mod bench;
pub mod check;
pub mod clean;
pub mod compare;
pub mod fit;
pub mod merge;
pub mod moduli;
pub mod plan;
pub mod report;
pub mod run;
pub mod schema;
pub mod slurm;
pub mod status;
pub mod sweep;
pub mod watch;

/// The first SIGTERM, SIGINT or SIGHUP (a closed terminal, a dropped ssh) sets the flag
/// (checkpoint and stop); a second one ends the process at once (exit 1), in case stopping
/// takes too long for whoever sent it.
pub fn stop_flag() -> anyhow::Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    use std::sync::Arc;
    let flag = Arc::new(std::sync::atomic::AtomicBool::new(false));
    for sig in [SIGTERM, SIGINT, SIGHUP] {
        signal_hook::flag::register_conditional_shutdown(sig, 1, Arc::clone(&flag))?;
        signal_hook::flag::register(sig, Arc::clone(&flag))?;
    }
    Ok(flag)
}

/// `--checkpoint-every SECONDS` as a period (0: none).
pub fn checkpoint_period(seconds: f64) -> anyhow::Result<Option<std::time::Duration>> {
    if !(seconds.is_finite() && (0.0..=1e9).contains(&seconds)) {
        anyhow::bail!(
            "--checkpoint-every {seconds:?}: expected a number of seconds in [0, 1e9] (0: only when stopped)"
        );
    }
    Ok((seconds > 0.0).then(|| std::time::Duration::from_secs_f64(seconds)))
}

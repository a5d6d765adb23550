//! Slurm job-array scripts for a sweep: an array whose tasks each run one cost-balanced
//! shard (`wetfoam sweep --shard auto`), and a merge job that depends on it and runs
//! `wetfoam merge` and `wetfoam fit`. Every value that reaches a script is validated (names,
//! partition, account, time) or single-quoted (paths; control characters refused), so none
//! can inject shell.
//!
//! Time limits: each task asks Slurm for SIGUSR1 `signal_lead` seconds before its limit
//! (`--signal=B:USR1@…`, to the batch shell, which passes it on to wetfoam as SIGTERM);
//! wetfoam then checkpoints its running replicas and exits 75, and the task requeues itself
//! (`scontrol requeue`, at most `max_requeues` times) to resume from the checkpoints. A plain
//! SIGTERM (scancel) also checkpoints, but does not requeue.

use super::checkpointed::EXIT_CHECKPOINTED;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, PartialEq)]
pub struct SlurmSpec {
    pub sweep: String,
    pub wetfoam: PathBuf,
    pub manifest: PathBuf,
    pub out: PathBuf,
    pub tasks: usize,
    pub cpus_per_task: usize,
    pub time: String,
    pub partition: Option<String>,
    pub account: Option<String>,
    /// Seconds between a running replica's checkpoints.
    pub checkpoint_every: u64,
    /// Seconds before the time limit at which Slurm sends SIGTERM.
    pub signal_lead: u64,
    /// How many times a task requeues itself after a checkpointed stop.
    pub max_requeues: u32,
    /// Extra `#SBATCH` options, each as sbatch takes it (`--mem=8G`, `--qos=long`).
    pub sbatch_args: Vec<String>,
    /// Shell lines run before wetfoam in each script (module loads, environment).
    pub preamble: String,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unsafe or invalid {what} {:?}: expected {expected}", crate::store::owned::shorten(.value, 80))]
pub struct UnsafeValue {
    pub what: &'static str,
    pub value: String,
    pub expected: &'static str,
}

fn token(what: &'static str, v: &str) -> Result<(), UnsafeValue> {
    let ok = !v.is_empty() && v.len() <= 64 && v.chars().all(|c| c.is_ascii_alphanumeric() || "._-".contains(c));
    if ok {
        Ok(())
    } else {
        Err(UnsafeValue {
            what,
            value: v.into(),
            expected: "1–64 characters from A–Z a–z 0–9 . _ -",
        })
    }
}

/// A validated Slurm time in seconds.
fn time(v: &str) -> Result<u64, UnsafeValue> {
    // [days-]hours[:minutes[:seconds]] or minutes, digits only
    let (days, rest) = v.split_once('-').map_or((None, v), |(d, r)| (Some(d), r));
    let digits = |s: &str, max: usize| !s.is_empty() && s.len() <= max && s.chars().all(|c| c.is_ascii_digit());
    let parts: Vec<&str> = rest.split(':').collect();
    let ok = days.is_none_or(|d| digits(d, 3))
        && (1..=3).contains(&parts.len())
        && digits(parts[0], 5)
        && parts[1..].iter().all(|p| digits(p, 2));
    if ok {
        let n: Vec<u64> = parts.iter().map(|p| p.parse().expect("digits")).collect();
        // minutes | minutes:seconds | hours:minutes:seconds; after days-: hours[:minutes[:seconds]]
        let secs = match (days, n.as_slice()) {
            (None, [m]) => m * 60,
            (None, [m, s]) => m * 60 + s,
            (_, [h, m, s]) => h * 3600 + m * 60 + s,
            (Some(_), [h]) => h * 3600,
            (Some(_), [h, m]) => h * 3600 + m * 60,
            _ => unreachable!("1 to 3 parts"),
        };
        Ok(days.map_or(0, |d| d.parse::<u64>().expect("digits") * 86400) + secs)
    } else {
        Err(UnsafeValue {
            what: "time",
            value: v.into(),
            expected: "a Slurm time such as 90, 12:00:00 or 1-00:00:00",
        })
    }
}

/// A path single-quoted for bash; control characters (newlines above all) are refused.
pub fn quote_path(what: &'static str, p: &Path) -> Result<String, UnsafeValue> {
    let s = p.to_str().ok_or_else(|| UnsafeValue {
        what,
        value: p.display().to_string(),
        expected: "a UTF-8 path",
    })?;
    if s.is_empty() || s.chars().any(|c| c.is_control()) {
        return Err(UnsafeValue {
            what,
            value: s.into(),
            expected: "a non-empty path without control characters",
        });
    }
    Ok(format!("'{}'", s.replace('\'', r"'\''")))
}

/// The array script and the merge script.
pub fn scripts(s: &SlurmSpec) -> Result<(String, String), UnsafeValue> {
    check_spec(s)?;
    let (bin, manifest, out) = (
        quote_path("wetfoam path", &s.wetfoam)?,
        quote_path("manifest path", &s.manifest)?,
        quote_path("output path", &s.out)?,
    );
    let logs = log_dir(s)?;
    let logs_str = logs.as_str();
    let head = |job: &str| {
        let mut h = format!(
            "#!/bin/bash\n#SBATCH --job-name=wetfoam-{}{job}\n#SBATCH --time={}\n",
            s.sweep, s.time
        );
        if let Some(p) = &s.partition {
            h += &format!("#SBATCH --partition={p}\n");
        }
        if let Some(a) = &s.account {
            h += &format!("#SBATCH --account={a}\n");
        }
        for arg in &s.sbatch_args {
            h += &format!("#SBATCH {arg}\n");
        }
        h
    };
    // the user's own lines (module loads), after the #SBATCH block, before anything runs
    let preamble = if s.preamble.is_empty() {
        String::new()
    } else {
        format!("# --preamble\n{}\n", s.preamble.trim_end())
    };
    // No `set -e`: the script must see wetfoam's exit code to decide on requeueing. Slurm's
    // warning before the time limit is USR1, so that a user's scancel (TERM) checkpoints
    // but is not undone by a requeue.
    let array = format!(
        "{}#SBATCH --array=0-{}\n#SBATCH --cpus-per-task={}\n#SBATCH --output={logs_str}/%A_%a.out\n\
         #SBATCH --open-mode=append\n#SBATCH --requeue\n#SBATCH --signal=B:USR1@{}\n\
         set -uo pipefail\n\
         requeue=0 stopped=0 pid=\n\
         # on either signal wetfoam checkpoints its running replicas and exits {EXIT_CHECKPOINTED}; the\n\
         # traps come first, so that a signal arriving before wetfoam starts is not lost\n\
         stop() {{ stopped=1; if [ -n \"$pid\" ]; then kill -TERM \"$pid\" 2>/dev/null; fi; }}\n\
         trap 'requeue=1; stop' USR1\n\
         trap 'stop' TERM\n\
         {preamble}\
         # one cost-balanced shard per array task; reruns skip what is complete and resume\n\
         # checkpoints; the log gets a line per finished replica and per checkpoint\n\
         {bin} sweep {manifest} --out {out} --shard auto --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\" --checkpoint-every {} &\n\
         pid=$!\n\
         if [ \"$stopped\" = 1 ]; then stop; fi\n\
         wait \"$pid\"; rc=$?\n\
         while kill -0 \"$pid\" 2>/dev/null; do wait \"$pid\"; rc=$?; done\n\
         # 143: killed by the forwarded TERM before it could install its handler (nothing lost\n\
         # beyond the last checkpoint)\n\
         if [ \"$requeue\" = 1 ] && {{ [ \"$rc\" -eq {EXIT_CHECKPOINTED} ] || [ \"$rc\" -eq 143 ]; }}; then\n\
         \x20 if [ \"${{SLURM_RESTART_COUNT:-0}}\" -lt {} ]; then\n\
         \x20   echo \"wetfoam: time limit near, checkpointed; requeueing job $SLURM_JOB_ID (restart ${{SLURM_RESTART_COUNT:-0}})\"\n\
         \x20   scontrol requeue \"$SLURM_JOB_ID\"\n\
         \x20 else\n\
         \x20   echo \"wetfoam: checkpointed, but requeued {} times already: resubmit to go on\"\n\
         \x20 fi\n\
         fi\n\
         exit \"$rc\"\n",
        head(""),
        s.tasks - 1,
        s.cpus_per_task,
        s.signal_lead,
        s.checkpoint_every,
        s.max_requeues,
        s.max_requeues,
    );
    let merge = format!(
        "{}#SBATCH --cpus-per-task=1\n#SBATCH --output={logs_str}/%j-merge.out\nset -euo pipefail\n\
         {preamble}{bin} merge {manifest} --out {out}\nexec {bin} fit {out} --quiet\n",
        head("-merge")
    );
    Ok((array, merge))
}

/// Every value that goes into a script is one Slurm and the shell read as meant.
fn check_spec(s: &SlurmSpec) -> Result<(), UnsafeValue> {
    token("sweep name", &s.sweep)?;
    let limit = time(&s.time)?;
    if limit == 0 {
        return Err(UnsafeValue {
            what: "time",
            value: s.time.clone(),
            expected: "a time limit above zero, such as 90 (minutes) or 12:00:00",
        });
    }
    if s.signal_lead >= limit {
        return Err(UnsafeValue {
            what: "signal lead",
            value: s.signal_lead.to_string(),
            expected: "fewer seconds than the time limit (the warning comes this long before it)",
        });
    }
    if let Some(p) = &s.partition {
        token("partition", p)?;
    }
    if let Some(a) = &s.account {
        token("account", a)?;
    }
    if !(1..=1000).contains(&s.tasks) {
        return Err(UnsafeValue {
            what: "task count",
            value: s.tasks.to_string(),
            expected: "1 to 1000 (sites cap arrays at MaxArraySize = 1001)",
        });
    }
    if !(1..=1024).contains(&s.cpus_per_task) {
        return Err(UnsafeValue {
            what: "cpus per task",
            value: s.cpus_per_task.to_string(),
            expected: "1 to 1024",
        });
    }
    for arg in &s.sbatch_args {
        // one #SBATCH line each: an option, no line break, nothing Slurm would not parse
        let ok = arg.starts_with('-') && !arg.chars().any(|c| c.is_control()) && arg.len() <= 200;
        if !ok {
            return Err(UnsafeValue {
                what: "sbatch argument",
                value: arg.clone(),
                expected: "an sbatch option such as --mem=8G or --qos=long, on one line",
            });
        }
    }
    if s.preamble.contains('\0') {
        return Err(UnsafeValue {
            what: "preamble",
            value: "(file contents)".into(),
            expected: "a text file of shell lines",
        });
    }
    Ok(())
}

/// The folder of the jobs' logs, as it appears in `#SBATCH --output`.
fn log_dir(s: &SlurmSpec) -> Result<String, UnsafeValue> {
    // #SBATCH lines are not shell: quoting does not apply there, so the log path must be plain
    let logs = s.out.join("slurm");
    let logs_str = logs.to_str().unwrap_or("");
    if logs_str.contains('%') {
        return Err(UnsafeValue {
            what: "output path",
            value: s.out.display().to_string(),
            expected: "a path without '%' (Slurm expands %j, %A, … in #SBATCH --output, so the logs would land elsewhere)",
        });
    }
    if logs_str
        .chars()
        .any(|c| c.is_whitespace() || "'\"$`\\;&|<>(){}*?#".contains(c))
    {
        return Err(UnsafeValue {
            what: "output path",
            value: s.out.display().to_string(),
            expected: "a path without spaces or shell metacharacters (it appears in #SBATCH --output)",
        });
    }
    Ok(logs_str.to_string())
}

//! Slurm job-array scripts for a sweep: an array whose tasks each run one cost-balanced
//! shard (`wetfoam sweep --shard auto`), and a merge job that depends on it and runs
//! `wetfoam merge` and `wetfoam fit`. Every value that reaches a script is validated (names,
//! partition, account, time) or single-quoted (paths; control characters refused), so none
//! can inject shell.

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
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unsafe or invalid {what} {value:?}: expected {expected}")]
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

fn time(v: &str) -> Result<(), UnsafeValue> {
    // [days-]hours[:minutes[:seconds]] or minutes, digits only
    let (days, rest) = v.split_once('-').map_or((None, v), |(d, r)| (Some(d), r));
    let digits = |s: &str, max: usize| !s.is_empty() && s.len() <= max && s.chars().all(|c| c.is_ascii_digit());
    let parts: Vec<&str> = rest.split(':').collect();
    let ok = days.is_none_or(|d| digits(d, 3))
        && (1..=3).contains(&parts.len())
        && digits(parts[0], 5)
        && parts[1..].iter().all(|p| digits(p, 2));
    if ok {
        Ok(())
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
    token("sweep name", &s.sweep)?;
    time(&s.time)?;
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
    let (bin, manifest, out) = (
        quote_path("wetfoam path", &s.wetfoam)?,
        quote_path("manifest path", &s.manifest)?,
        quote_path("output path", &s.out)?,
    );
    // #SBATCH lines are not shell: quoting does not apply there, so the log path must be plain
    let logs = s.out.join("slurm");
    let logs_str = logs.to_str().unwrap_or("");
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
        h
    };
    let array = format!(
        "{}#SBATCH --array=0-{}\n#SBATCH --cpus-per-task={}\n#SBATCH --output={logs_str}/%A_%a.out\nset -euo pipefail\n\
         # one cost-balanced shard per array task; reruns skip what is complete\n\
         exec {bin} sweep {manifest} --out {out} --shard auto --jobs \"${{SLURM_CPUS_PER_TASK:-1}}\" --quiet\n",
        head(""),
        s.tasks - 1,
        s.cpus_per_task
    );
    let merge = format!(
        "{}#SBATCH --cpus-per-task=1\n#SBATCH --output={logs_str}/%j-merge.out\nset -euo pipefail\n\
         {bin} merge {manifest} --out {out}\nexec {bin} fit {out} --quiet\n",
        head("-merge")
    );
    Ok((array, merge))
}

//! Sharding a plan for job arrays: a deterministic, cost-balanced split (longest processing
//! time first: replicas by decreasing cost, ties by run_id, each to the shard with the least
//! cost so far, ties to the lowest shard), so every replica lands in exactly one shard.

use super::expand::Replica;

/// Shard `i` of `n` (0-based).
pub fn shard(plan: &[Replica], i: usize, n: usize) -> Vec<Replica> {
    assert!(n >= 1 && i < n, "shard {i}/{n}");
    let mut order: Vec<&Replica> = plan.iter().collect();
    order.sort_by(|a, b| b.cost().total_cmp(&a.cost()).then_with(|| a.run_id.cmp(&b.run_id)));
    let mut load = vec![0.0f64; n];
    let mut out = vec![];
    for r in order {
        let k = (0..n)
            .min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b)))
            .expect("n >= 1");
        load[k] += r.cost();
        if k == i {
            out.push(r.clone());
        }
    }
    out
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShardError {
    #[error("--shard {0:?}: expected I/N with 0 <= I < N, or `auto`")]
    Syntax(String),
    #[error("--shard auto: {0} is not set (not inside a Slurm job array?)")]
    NoArray(&'static str),
    #[error("--shard auto: {name} = {value:?} is not a number")]
    BadEnv { name: &'static str, value: String },
}

/// Parse `I/N`, or `auto` from SLURM_ARRAY_TASK_ID (minus SLURM_ARRAY_TASK_MIN when set) and
/// SLURM_ARRAY_TASK_COUNT.
pub fn parse(s: &str, env: impl Fn(&str) -> Option<String>) -> Result<(usize, usize), ShardError> {
    if s == "auto" {
        let num = |name: &'static str| -> Result<Option<usize>, ShardError> {
            match env(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| ShardError::BadEnv { name, value: v }),
            }
        };
        let id = num("SLURM_ARRAY_TASK_ID")?.ok_or(ShardError::NoArray("SLURM_ARRAY_TASK_ID"))?;
        let count = num("SLURM_ARRAY_TASK_COUNT")?.ok_or(ShardError::NoArray("SLURM_ARRAY_TASK_COUNT"))?;
        let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
        let i = id.checked_sub(min).ok_or_else(|| ShardError::Syntax(s.into()))?;
        return if i < count {
            Ok((i, count))
        } else {
            Err(ShardError::Syntax(format!("auto = {i}/{count}")))
        };
    }
    let (a, b) = s.split_once('/').ok_or_else(|| ShardError::Syntax(s.into()))?;
    let (i, n): (usize, usize) = (
        a.parse().map_err(|_| ShardError::Syntax(s.into()))?,
        b.parse().map_err(|_| ShardError::Syntax(s.into()))?,
    );
    if n == 0 || i >= n {
        return Err(ShardError::Syntax(s.into()));
    }
    Ok((i, n))
}

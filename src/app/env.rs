//! What the process learns from its environment: the host name and Slurm's job variables. The
//! layers below take these as resolved values.

use crate::store::shard::ShardOrigin;

/// An environment variable, if set (and Unicode).
pub fn var(name: &str) -> Option<String> {
    std::env::var(name).ok()
}

/// The name of this host: the kernel's, else `HOSTNAME`, else `unknown`.
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .ok()
        .filter(|h| !h.is_empty())
        .or_else(|| var("HOSTNAME"))
        .unwrap_or_else(|| "unknown".into())
}

/// Where a shard runs: this host and the Slurm job it is a task of (if any).
pub fn shard_origin() -> ShardOrigin {
    ShardOrigin {
        host: hostname(),
        slurm_job_id: var("SLURM_JOB_ID"),
        slurm_array_job_id: var("SLURM_ARRAY_JOB_ID"),
        slurm_array_task_id: var("SLURM_ARRAY_TASK_ID"),
    }
}

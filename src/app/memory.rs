//! The process's own memory use, for the manifest ([`MemorySample`]): resident set size now and
//! its peak, read from Linux's `/proc/self/status` (`VmRSS`, `VmHWM`). Elsewhere, or if the file
//! cannot be read, the figures are absent rather than invented.

use crate::store::manifest::{MemorySample, MemoryStage};

/// (`VmRSS`, `VmHWM`) of this process in MiB, if the system tells.
pub fn rss_and_peak_mib() -> Option<(f64, f64)> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    parse_status(&status)
}

fn parse_status(status: &str) -> Option<(f64, f64)> {
    let kib = |key: &str| -> Option<f64> {
        let line = status.lines().find(|l| l.starts_with(key))?;
        let value = line[key.len()..].trim().strip_suffix("kB")?.trim();
        value.parse::<f64>().ok()
    };
    Some((kib("VmRSS:")? / 1024.0, kib("VmHWM:")? / 1024.0))
}

/// Samples memory each time the run passes another `step_percent` of its tasks.
#[derive(Debug)]
pub struct MemoryLog {
    step_percent: u32,
    next_percent: u32,
    samples: Vec<MemorySample>,
}

impl MemoryLog {
    /// A log that samples at every `step_percent` % (1 to 100) of the tasks.
    pub fn new(step_percent: u32) -> Self {
        let step_percent = step_percent.clamp(1, 100);
        Self {
            step_percent,
            next_percent: step_percent,
            samples: Vec::new(),
        }
    }

    /// Records the samples due now that `done` of `total` tasks are finished.
    pub fn progress(&mut self, done: u64, total: u64) {
        if total == 0 {
            return;
        }
        let percent = (done.min(total) * 100 / total) as u32;
        if percent < self.next_percent {
            return;
        }
        // One sample for however many thresholds were crossed since the last call.
        while self.next_percent <= percent {
            self.next_percent += self.step_percent;
        }
        self.record(percent, MemoryStage::Simulating);
    }

    /// Records a sample at a stage.
    pub fn record(&mut self, percent_done: u32, stage: MemoryStage) {
        self.samples.extend(sample(percent_done, stage));
    }

    /// The samples so far.
    pub fn samples(&self) -> &[MemorySample] {
        &self.samples
    }

    /// The samples, for the manifest.
    pub fn into_samples(self) -> Vec<MemorySample> {
        self.samples
    }
}

/// One sample now, at `percent_done` % of the tasks and `stage`, if the system tells.
pub fn sample(percent_done: u32, stage: MemoryStage) -> Option<MemorySample> {
    let (rss_mib, peak_rss_mib) = rss_and_peak_mib()?;
    Some(MemorySample {
        percent_done,
        stage,
        rss_mib,
        peak_rss_mib,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_resident_set_lines_of_proc_status() {
        let status =
            "Name:\tfogcal\nVmPeak:\t  900000 kB\nVmHWM:\t   204800 kB\nVmRSS:\t   102400 kB\n";
        assert_eq!(parse_status(status), Some((100.0, 200.0)));
        assert_eq!(parse_status("Name:\tfogcal\n"), None);
    }

    #[test]
    fn samples_once_per_step_crossed() {
        let mut log = MemoryLog::new(10);
        for done in 0..=1000 {
            log.progress(done, 1000);
        }
        if cfg!(target_os = "linux") {
            let percents: Vec<u32> = log.samples().iter().map(|s| s.percent_done).collect();
            assert_eq!(percents, (1..=10).map(|k| 10 * k).collect::<Vec<_>>());
            assert!(log.samples().iter().all(|s| s.peak_rss_mib >= s.rss_mib));
        }
        // A jump across several thresholds gives one sample.
        let mut log = MemoryLog::new(10);
        log.progress(0, 10);
        log.progress(10, 10);
        assert!(log.samples().len() <= 1);
    }
}

//! Orientation runs of the paper's experiment (600 s at 100 Hz), repeated: a target for
//! profilers (`valgrind --tool=callgrind target/release/examples/profile_run`) and a quick
//! timing of each vector width.
//! Usage: `profile_run [REPEATS] [LANES] [CONFIG]`: `LANES` is 1 (`single`, one orientation run
//! at a time), 2 (`pairs`), 4, 8 or 16 (that many runs stepped together; default: the CPU's);
//! `CONFIG`: a sweep file instead of the paper's, e.g. one with colored noise, run at its first
//! noise level.
use fogcal::config::Config;
use fogcal::model::experiment::{Estimates, Experiment, RunRequest, Scratch, UnitNoise};
use fogcal::model::lanes::Width;

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let lanes = match std::env::args().nth(2).as_deref() {
        None => Width::detect().lanes(),
        Some("single") => 1,
        Some("pairs") => 2,
        Some(n) => n.parse().expect("LANES: 1, 2, 4, 8 or 16"),
    };
    let (cfg, sigma_rad_s) = match std::env::args().nth(3) {
        Some(path) => {
            let cfg = Config::from_file(std::path::Path::new(&path)).expect("configuration");
            let sigma = cfg.points[0].level.sigma_rad_s;
            (cfg, sigma)
        }
        None => (Config::paper(), 1e-7),
    };
    let exp = Experiment::new(cfg.spec(0)).expect("config");
    let mut scratch = Scratch::default();
    // Run r of a batch: orientation r mod K of the unit of seed r div K (more lanes than
    // orientations take the next unit's, as the sweep's groups do).
    let k = exp.orientation_count();
    let units: Vec<UnitNoise> = (0..lanes.div_ceil(k) as u32)
        .map(|seed| UnitNoise {
            sigma_index: 0,
            sigma_rad_s,
            seed,
        })
        .collect();
    let used = Estimates::initial();
    let requests: Vec<RunRequest> = (0..lanes)
        .map(|r| RunRequest {
            k: r % k,
            pass: 0,
            noise: &units[r / k],
            used: &used,
        })
        .collect();
    let start = std::time::Instant::now();
    for _ in 0..repeats {
        if lanes == 1 {
            let o = exp.run_orientation(0, 0, &units[0], &used, &mut scratch);
            std::hint::black_box(o.expect("run"));
        } else {
            let width = Width::from_lanes(lanes).expect("LANES: 1, 2, 4, 8 or 16");
            for o in exp.run_requests(&requests, width, &mut scratch) {
                std::hint::black_box(o.expect("run"));
            }
        }
    }
    let runs = lanes * repeats;
    let per_step = start.elapsed().as_secs_f64() / (runs * exp.steps_per_run()) as f64;
    let how = Width::from_lanes(lanes).map_or("scalar", |w| w.implementation());
    println!(
        "{lanes} lanes ({how}): {:.1} ns per IMU step",
        per_step * 1e9
    );
}

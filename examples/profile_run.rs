//! Orientation runs of the paper's experiment (600 s at 100 Hz), repeated: a target for
//! profilers (`valgrind --tool=callgrind target/release/examples/profile_run`) and a quick
//! timing of each vector width.
//! Usage: `profile_run [REPEATS] [LANES] [CONFIG]`: `LANES` is 1 (`single`, one orientation run
//! at a time), 2 (`pairs`), 4 or 8 (that many runs stepped together; default: the CPU's widest);
//! `CONFIG`: a sweep file instead of the paper's, e.g. one with colored noise, run at its first
//! noise level.
use fogcal::config::Config;
use fogcal::model::experiment::{Estimates, Experiment, Scratch, UnitNoise};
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
        Some(n) => n.parse().expect("LANES: 1, 2, 4 or 8"),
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
    let noise = UnitNoise {
        sigma_index: 0,
        sigma_rad_s,
        seed: 0,
    };
    let used = Estimates::initial();
    let start = std::time::Instant::now();
    for _ in 0..repeats {
        if lanes == 1 {
            let o = exp.run_orientation(0, 0, &noise, &used, &mut scratch);
            std::hint::black_box(o.expect("run"));
        } else {
            let width = Width::from_lanes(lanes).expect("LANES: 1, 2, 4 or 8");
            let o = exp.run_orientations(0, lanes, width, 0, &noise, &used, &mut scratch);
            std::hint::black_box(o.expect("run"));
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

//! One orientation run of the paper's experiment (600 s at 100 Hz), repeated: a target for
//! profilers (`valgrind --tool=callgrind target/release/examples/profile_run`).
//! Usage: `profile_run [REPEATS] [pairs]` (`pairs`: two orientations stepped together).
use fogcal::config::Config;
use fogcal::experiment::{Estimates, Experiment, Scratch, UnitNoise};

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let exp = Experiment::new(&Config::paper()).expect("paper config");
    let mut scratch = Scratch::default();
    let noise = UnitNoise {
        sigma_index: 0,
        sigma_rad_s: 1e-7,
        seed: 0,
    };
    let pairs = std::env::args().nth(2).is_some_and(|a| a == "pairs");
    let used = Estimates::initial();
    let start = std::time::Instant::now();
    for _ in 0..repeats {
        if pairs {
            let o = exp.run_orientation_pair(0, 0, &noise, &used, &mut scratch);
            std::hint::black_box(o.expect("run"));
        } else {
            let o = exp.run_orientation(0, 0, &noise, &used, &mut scratch);
            std::hint::black_box(o.expect("run"));
        }
    }
    let runs = if pairs { 2 * repeats } else { repeats };
    let per_step = start.elapsed().as_secs_f64() / (runs * exp.steps_per_run()) as f64;
    println!("{:.1} ns per IMU step", per_step * 1e9);
}

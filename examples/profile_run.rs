//! One orientation run of the paper's experiment (600 s at 100 Hz), repeated: a target for
//! profilers (`valgrind --tool=callgrind target/release/examples/profile_run`).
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
    let start = std::time::Instant::now();
    for _ in 0..repeats {
        let o = exp
            .run_orientation(0, 0, &noise, &Estimates::initial(), &mut scratch)
            .expect("run");
        std::hint::black_box(o);
    }
    let per_step = start.elapsed().as_secs_f64() / (repeats * exp.steps_per_run()) as f64;
    println!("{:.1} ns per IMU step", per_step * 1e9);
}

//! Benchmarks of the calibration chain (issues 3 and 18): one navigator step, one polynomial fit,
//! one orientation run (600 s at 100 Hz, simulation + identification), 2, 4 and 8 orientation runs
//! stepped together in vector lanes (what a sweep task runs at each width; eight lanes run as two
//! AVX2 halves on CPUs without AVX-512F), and a small whole sweep on 1 and 2 threads at the CPU's
//! widest width, and the predicted spread of one grid point (issue 15: the adjoint pass of every
//! orientation and pass, on one thread). Throughput is reported in IMU steps per second.

use std::hint::black_box;
use std::sync::atomic::AtomicBool;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use fogcal::config::{Config, PAPER_TOML, RawConfig, RawGrid};
use fogcal::engine::scheduler::{self, Progress, SweepOptions};
use fogcal::model::experiment::{Estimates, Experiment, Scratch, UnitNoise};
use fogcal::model::lanes::Width;
use fogcal::model::navigator::{self, NavParams, NavState};
use fogcal::model::polyfit::ChebyshevFit;
use fogcal::model::prediction::{Plan, covariance};
use fogcal::model::sequence_experiment::{SequenceEstimates, SequenceExperiment};
use fogcal::model::spec::{FilterSpec, Method, SequenceSpec};
use fogcal::model::table_sequence::{TableSequence, TurnProfile};
use nalgebra::Vector3;

fn navigator_step(c: &mut Criterion) {
    let cfg = Config::paper();
    let spec = cfg.spec(0);
    let p = NavParams::new(&spec.site, spec.dt(), true);
    let mut g = c.benchmark_group("navigator");
    g.throughput(Throughput::Elements(1));
    g.bench_function("step", |b| {
        let mut x = NavState::at_rest(Vector3::zeros());
        let dn = Vector3::new(1e-6, 2e-7, -3e-6);
        b.iter(|| navigator::step(&p, black_box(&mut x), black_box(&dn)))
    });
    g.finish();
}

fn fit(c: &mut Criterion) {
    let n = 60_001;
    let f = ChebyshevFit::new(n, 12, 600.0).unwrap();
    let record: Vec<[f64; 6]> = (0..n).map(|i| [i as f64 * 1e-6; 6]).collect();
    let mut g = c.benchmark_group("polyfit");
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("degree12_6x60001", |b| b.iter(|| f.fit(black_box(&record))));
    g.finish();
}

fn orientation_run(c: &mut Criterion) {
    let cfg = Config::paper();
    let exp = Experiment::new(cfg.spec(0)).unwrap();
    let mut scratch = Scratch::default();
    let used = Estimates::initial();
    let mut g = c.benchmark_group("orientation_run");
    g.sample_size(20);
    let noise = UnitNoise {
        sigma_index: 0,
        sigma_rad_s: 1e-7,
        seed: 0,
    };
    // One orientation run per lane, stepped together (what a sweep task runs at that width).
    for width in Width::ALL {
        let n = width.lanes();
        g.throughput(Throughput::Elements((n * exp.steps_per_run()) as u64));
        g.bench_function(format!("lanes{n}_600s_100Hz_sigma1e-7"), |b| {
            b.iter(|| {
                exp.run_orientations(0, n, width, 0, &noise, &used, &mut scratch)
                    .unwrap()
            })
        });
    }
    g.throughput(Throughput::Elements(exp.steps_per_run() as u64));
    for sigma in [0.0, 1e-7] {
        let noise = UnitNoise {
            sigma_index: 0,
            sigma_rad_s: sigma,
            seed: 0,
        };
        g.bench_function(format!("600s_100Hz_sigma{sigma:e}"), |b| {
            b.iter(|| {
                exp.run_orientation(0, 0, &noise, &used, &mut scratch)
                    .unwrap()
            })
        });
    }
    g.finish();
}

fn small_sweep(c: &mut Criterion) {
    let mut raw: RawConfig = toml::from_str(PAPER_TOML).unwrap();
    raw.noise.sigma_rad_s = Some(RawGrid::List(vec![1e-8, 1e-7]));
    raw.noise.seeds = 4;
    let cfg = Config::validate(raw).unwrap();
    let exps = fogcal::engine::plan::experiments(&cfg).unwrap();
    let exp = &exps[0];
    let units = fogcal::engine::plan::units(&cfg);
    let steps = units.len() as u64
        * u64::from(exp.passes())
        * (exp.runs_per_pass() * exp.steps_per_run()) as u64;
    let mut g = c.benchmark_group("sweep");
    g.throughput(Throughput::Elements(steps));
    g.sample_size(10);
    for threads in [1, 2] {
        g.bench_function(format!("8units_threads{threads}"), |b| {
            b.iter(|| {
                let (tx, rx) = std::sync::mpsc::sync_channel(1024);
                let cancel = AtomicBool::new(false);
                let opts = SweepOptions {
                    threads,
                    max_units_in_flight: 0,
                    lanes: Width::detect(),
                };
                scheduler::run(
                    &exps,
                    units.clone(),
                    opts,
                    &cancel,
                    &Progress::default(),
                    tx,
                )
                .unwrap();
                rx.iter().count()
            })
        });
    }
    g.finish();
}

/// One pass of the 19-position sequence (turns of 90 deg at 9 deg/s, 20 s dwells: 560 s) at
/// 100 Hz with the paper's truth, a navigation-grade accelerometer triad and white noise: the
/// record, the computer, the 30-state filter every 0.1 s and the dwell averages (issue 17).
/// Throughput in IMU steps, as the orientation runs above.
fn sequence_pass(c: &mut Criterion) {
    let cfg = Config::paper();
    let mut spec = cfg.spec(0).clone();
    spec.sequence = Some(SequenceSpec {
        sequence: TableSequence::nineteen_position(
            TableSequence::nineteen_position_start(),
            9f64.to_radians(),
            20.0,
            TurnProfile::Smooth,
        ),
        filter: FilterSpec {
            measurement_interval_s: 0.1,
            priors: fogcal::model::spec::FilterPriors::default(),
        },
    });
    spec.methods = Method::SEQUENCE.to_vec();
    spec.accelerometer =
        Some(fogcal::model::accelerometer::AccelerometerTruth::navigation_grade(1e-4));
    let exp = SequenceExperiment::new(&spec).unwrap();
    let noise = UnitNoise {
        sigma_index: 0,
        sigma_rad_s: 1e-7,
        seed: 0,
    };
    let used = SequenceEstimates::initial();
    let mut g = c.benchmark_group("sequence_pass");
    g.sample_size(10);
    g.throughput(Throughput::Elements(exp.steps_per_run() as u64));
    g.bench_function("nineteen_position_560s_100Hz_interval0.1s", |b| {
        b.iter(|| exp.run_pass(0, &noise, &used).unwrap())
    });
    g.finish();
}

/// The prediction of one grid point of the paper's experiment (600 s at 100 Hz, 12 orientations,
/// the first pass and one feedback pass): every orientation's sums (the backward pass through the
/// linearised chain of each pass, in batches of orientations at the CPU's widest width, as
/// `fogcal predict` and `fogcal run` compute them), the feedback's propagation and the
/// predictions of one noise level, on one thread. The noiseless chain (`Plan::new`) is built
/// once, outside. Throughput in adjoint steps (orientations x passes x samples).
fn prediction(c: &mut Criterion) {
    let mut raw: RawConfig = toml::from_str(PAPER_TOML).unwrap();
    raw.noise.sigma_rad_s = Some(RawGrid::List(vec![1e-7]));
    raw.identification.iterations = 1;
    let cfg = Config::validate(raw).unwrap();
    let spec = cfg.spec(0);
    let plan = Plan::new(spec).unwrap();
    let taus = covariance::correlation_times(&[spec.noise_model]);
    let steps =
        plan.orientation_count() as u64 * u64::from(plan.passes()) * spec.autonomous_samples as u64;
    let mut g = c.benchmark_group("prediction");
    g.sample_size(10);
    g.throughput(Throughput::Elements(steps));
    g.bench_function("paper_600s_100Hz", |b| {
        b.iter(|| {
            let sums: Vec<_> = plan
                .orientation_batches(Width::detect())
                .into_iter()
                .flat_map(|ks| plan.batch_sums(ks, &taus).unwrap())
                .collect();
            plan.predict(&plan.basis(sums, &taus), 1e-7, &spec.noise_model)
                .unwrap()
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    navigator_step,
    fit,
    orientation_run,
    small_sweep,
    sequence_pass,
    prediction
);
criterion_main!(benches);

//! The design-independent cycle simulation (issue 3): one WLTC at 10 ms with the full time
//! series, into a new trace ([`Simulator::operating_trace`]) and refilling one
//! ([`Simulator::operating_trace_into`]), and totals only ([`Simulator::cycle_totals`]), with and
//! without start-stop, and the per-cycle set-up around it. Throughput is in simulation steps, so
//! criterion prints steps per second; ns per step = 1e9 / that. `memory/first_touch` measures
//! what the machine charges for mapping fresh memory, the difference between the first two.
use std::hint::black_box;
use std::time::Duration;

use at_model::config::Config;
use at_model::cycle;
use at_model::sim::Simulator;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

/// The simulation step of the targets \[s\].
const STEP_S: f64 = 0.01;

fn wltc(c: &mut Criterion) {
    let sim = Simulator::new(&Config::default()).expect("the default config is valid");
    let wltc = cycle::builtin("wltc3b")
        .and_then(|c| c.resample(STEP_S))
        .expect("the shipped WLTC resamples");
    let mut g = c.benchmark_group("wltc_10ms");
    g.throughput(Throughput::Elements(wltc.speed_ms.len() as u64));
    for ss in [false, true] {
        g.bench_function(format!("trace/start_stop={ss}"), |b| {
            b.iter(|| sim.operating_trace(black_box(&wltc), ss))
        });
        let mut refilled = sim.operating_trace(&wltc, ss);
        g.bench_function(format!("trace_into/start_stop={ss}"), |b| {
            b.iter(|| {
                sim.operating_trace_into(black_box(&wltc), ss, &mut refilled);
                refilled.len()
            })
        });
        g.bench_function(format!("totals/start_stop={ss}"), |b| {
            b.iter(|| sim.cycle_totals(black_box(&wltc), ss))
        });
    }
    g.finish();
}

fn setup(c: &mut Criterion) {
    let cfg = Config::default();
    let mut g = c.benchmark_group("setup");
    g.bench_function("simulator_new", |b| {
        b.iter(|| Simulator::new(black_box(&cfg)).map(|s| s.fluid().nu_m2s))
    });
    let raw = cycle::builtin("wltc3b").expect("the shipped WLTC parses");
    g.bench_function("wltc_resample_10ms", |b| {
        b.iter(|| black_box(&raw).resample(STEP_S).map(|r| r.speed_ms.len()))
    });
    g.finish();
}

fn all_cycles(c: &mut Criterion) {
    let sim = Simulator::new(&Config::default()).expect("the default config is valid");
    let cycles: Vec<_> = cycle::builtin_names()
        .iter()
        .map(|n| {
            cycle::builtin(n)
                .and_then(|c| c.resample(STEP_S))
                .expect("the shipped cycles resample")
        })
        .collect();
    let steps: usize = cycles.iter().map(|c| c.speed_ms.len()).sum();
    let mut g = c.benchmark_group("all_cycles_10ms");
    // Both traces of every cycle, as a sweep builds them (with and without start-stop).
    g.throughput(Throughput::Elements(2 * steps as u64));
    g.bench_function("traces", |b| {
        b.iter(|| {
            cycles
                .iter()
                .map(|c| {
                    sim.operating_trace(black_box(c), true).len()
                        + sim.operating_trace(black_box(c), false).len()
                })
                .sum::<usize>()
        })
    });
    g.finish();
}

/// Allocating and writing as many fresh bytes as one WLTC trace holds (its columns' capacity,
/// ≈ 42 MB): the kernel maps and zeroes every 4 KiB page on its first write, the part of
/// `trace` that `trace_into` does not pay. Throughput in pages.
fn memory(c: &mut Criterion) {
    let sim = Simulator::new(&Config::default()).expect("the default config is valid");
    let wltc = cycle::builtin("wltc3b")
        .and_then(|c| c.resample(STEP_S))
        .expect("the shipped WLTC resamples");
    let t = sim.operating_trace(&wltc, true);
    // Per step: the 3 columns copied from the cycle, the 20 f64 columns of the loop and one
    // slip column per element (8 bytes each), and the 6 small columns (gear u8, mask u32 and
    // four 1-byte flags and phases: 9 bytes); see `OperatingTrace`.
    let f64s = 3 + 20 + t.element_slip_power_w.len();
    let bytes = wltc.speed_ms.len() * (8 * f64s + 9);
    let mut g = c.benchmark_group("memory");
    g.throughput(Throughput::Elements(bytes.div_ceil(4096) as u64));
    g.bench_function("first_touch_one_wltc_trace", |b| {
        b.iter(|| {
            let v = vec![1u8; black_box(bytes)];
            v[bytes / 2]
        })
    });
    g.bench_function("rewrite_one_wltc_trace", |b| {
        let mut v = vec![0u8; bytes];
        b.iter(|| {
            v.fill(black_box(1));
            v[bytes / 2]
        })
    });
    g.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5))
}

criterion_group! {
    name = benches;
    config = config();
    targets = wltc, setup, all_cycles, memory
}
criterion_main!(benches);

//! Results made up for the figures' tests, through `stats.csv`'s own form.

use rmuq::Series;

use crate::results::{About, Results, parse_stats};

/// The statistics of one metric at one time: mean, std, min, max, p05, p50, p95.
pub type Stats = [f64; 7];

/// A metric whose samples spread by `spread` around `mean`: the bands are
/// symmetric, p05–p95 is half the min–max range.
pub fn spread(mean: f64, spread: f64) -> Stats {
    [mean, spread / 2.0, mean - spread, mean + spread, mean - spread / 2.0, mean, mean + spread / 2.0]
}

/// `steps` steps of 5 ms of `metrics` for each of `series`, valued by `value(series, metric, t)`.
pub fn results(
    series: &[Series],
    metrics: &[&str],
    steps: usize,
    value: impl Fn(Series, &str, f64) -> Stats,
) -> Results {
    let mut text = format!("{}\n", rmuq::report::STATS_HEADER);
    for step in 0..steps {
        let t = step as f64 * 0.005;
        for s in series {
            for m in metrics {
                let v = value(*s, m, t).map(|x| x.to_string()).join(",");
                text.push_str(&format!("{},{step},{t},{m},{v},10\n", s.name()));
            }
        }
    }
    Results { series: parse_stats(&text).expect("made-up rows parse"), schedule: None, about: About::default() }
}

/// The metrics a 3-(P)RRR reports, in its order (`PLANAR_METRICS`, then
/// `TORQUE_METRICS`).
pub const PRRR3: [&str; 12] =
    ["e_x", "e_phi", "x_e", "y_e", "phi_e", "delta", "track_x", "track_phi", "dev_x", "dev_phi", "tau", "tau_max"];

/// A compare study of the 3-(P)RRR over 1 s: the nominal sample tracks a
/// reach, and each uncertain series spreads about it by about 1e-4 (m or
/// rad), the random-matrix one twice the parametric one.
pub fn prrr3() -> Results {
    let mut r = results(&Series::ALL, &PRRR3, 201, |s, m, t| {
        let width = match s {
            Series::Nominal => 0.0,
            Series::Parametric => 1e-4,
            Series::RandomMatrix => 2e-4,
        };
        let reach = 0.1 * (1.0 - t);
        let wobble = (6.0 * t).sin().abs();
        match m {
            "dev_x" | "dev_phi" => {
                let mean = width * wobble;
                [mean, width / 4.0, 0.0, 2.0 * mean, 0.2 * mean, mean, 1.6 * mean]
            }
            "track_x" | "track_phi" => spread(0.01 * wobble, width),
            "e_x" | "e_phi" => spread(reach, width),
            "tau" | "tau_max" => spread(20.0 * wobble, 100.0 * width),
            _ => spread(0.3 + 0.1 * t, width),
        }
    });
    r.about = About { name: "paper".into(), mechanism: "prrr3".into(), coordinates: vec![] };
    r
}

//! Batches change the speed, never a number: every lane of a batched
//! evaluation carries exactly the bits of the same evaluation on one sample,
//! whatever the other lanes hold (other robots, other states, loops that do
//! not close, singular or indefinite matrices).

use nalgebra::{Matrix4, Vector4};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use rmuq::engine::{dispersion, dispersions};
use rmuq::factor::{Lu, Square, cholesky_rows, cholesky_solve_rows, rows};
use rmuq::lanes::{LANES, Lanes, Real};
use rmuq::mechanism::{Arm2r, Batched, Dynamics, Lanewise, Mechanism, Prrr3, Reduced, ReducedBatch, Targets};
use rmuq::normal::Normal;
use rmuq::rng::{self, Purpose};
use rmuq::wishart::{Ensemble, Germ, GermFactor};

fn normal(rng: &mut impl Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// A 3-(P)RRR robot with every parameter moved by a few percent of its size.
fn robot(rng: &mut impl Rng) -> <Prrr3 as Dynamics<4>>::Prepared {
    let mut p = Prrr3::new().params(&Prrr3::new().nominal_values());
    for (x, std) in p.iter_mut().zip(Prrr3::new().std_values()) {
        *x += std * normal(rng);
    }
    Prrr3::new().prepare(&p, None)
}

/// A state near the task; `far` puts it where the loops cannot close.
fn state(rng: &mut impl Rng, far: bool) -> (Vector4<f64>, Vector4<f64>) {
    let reach = if far { 5.0 } else { 0.0 };
    let z = Vector4::new(0.35 + reach + 0.03 * normal(rng), 0.35 + 0.03 * normal(rng), 0.1 * normal(rng), 0.05);
    (z, Vector4::from_fn(|_, _| 0.3 * normal(rng)))
}

fn lanes<const N: usize>(each: &[[f64; N]; LANES]) -> [Lanes; N] {
    std::array::from_fn(|i| Lanes(std::array::from_fn(|l| each[l][i])))
}

fn square_lanes<const N: usize>(each: &[Square<f64, N>; LANES]) -> Square<Lanes, N> {
    std::array::from_fn(|r| std::array::from_fn(|c| Lanes(std::array::from_fn(|l| each[l][r][c]))))
}

fn bits(x: f64) -> u64 {
    x.to_bits()
}

fn assert_lane<const N: usize>(batch: &Square<Lanes, N>, l: usize, one: &Square<f64, N>, what: &str) {
    for r in 0..N {
        for c in 0..N {
            assert_eq!(bits(batch[r][c].0[l]), bits(one[r][c]), "{what}, lane {l}, ({r}, {c})");
        }
    }
}

#[test]
fn the_batched_model_gives_each_lane_its_own_bits() {
    let mut rng = rng::stream(&rng::key(11, Purpose::Parametric), 0, 0);
    for round in 0..200 {
        let robots: [_; LANES] = std::array::from_fn(|_| robot(&mut rng));
        // One lane in eight cannot close its loops.
        let states: [_; LANES] = std::array::from_fn(|l| state(&mut rng, (round + l) % 8 == 0));
        let z = lanes(&states.map(|s| s.0.into()));
        let zd = lanes(&states.map(|s| s.1.into()));
        let batch = Prrr3::new().reduced_batch(&Prrr3::new().batch(robots.each_ref()), &z, &zd);
        let (e, e_closes) = Prrr3::new().input_matrix_batch(&Prrr3::new().batch(robots.each_ref()), &z);
        for l in 0..LANES {
            let one = Prrr3::new().reduced_with(&robots[l], &states[l].0, &states[l].1);
            assert_eq!(batch.closes[l], one.is_some(), "round {round}, lane {l}");
            assert_eq!(e_closes[l], one.is_some(), "round {round}, lane {l}");
            if let Some(one) = one {
                assert_lane(&batch.m, l, &rows(&one.m), "M~");
                assert_lane(&batch.c, l, &rows(&one.c), "C~");
                assert_lane(&batch.e, l, &rows(&one.e), "E~");
                assert_lane(&e, l, &rows(&one.e), "E~ alone");
                assert_eq!(batch.get(l), Some(one));
            }
        }
    }
}

#[test]
fn robots_written_into_their_lanes_are_the_robots_batched() {
    let nominal = Prrr3::new().params(&Prrr3::new().nominal_values());
    let base = Prrr3::new().prepare(&nominal, None);
    let mut rng = rng::stream(&rng::key(14, Purpose::Parametric), 0, 0);
    for round in 0..50 {
        let mut written = Prrr3::new().batch([&base; LANES]);
        let robots: [_; LANES] = std::array::from_fn(|l| {
            let mut p = nominal;
            // Lane 0 keeps the nominal robot: its prepared values come from `base`.
            for (i, std) in Prrr3::new().std_values().into_iter().enumerate().filter(|_| l > 0) {
                p[i] += std * normal(&mut rng);
                Prrr3::new().set_lane_param(&mut written, l, i, p[i]);
            }
            Prrr3::new().prepare_lane(&mut written, l, &base);
            Prrr3::new().prepare(&p, None)
        });
        let states: [_; LANES] = std::array::from_fn(|_| state(&mut rng, false));
        let (z, zd) = (lanes(&states.map(|s| s.0.into())), lanes(&states.map(|s| s.1.into())));
        let (a, b) = (
            Prrr3::new().reduced_batch(&written, &z, &zd),
            Prrr3::new().reduced_batch(&Prrr3::new().batch(robots.each_ref()), &z, &zd),
        );
        assert_eq!(a.closes, b.closes, "round {round}");
        for l in (0..LANES).filter(|&l| b.closes[l]) {
            assert_eq!(a.get(l), b.get(l), "round {round}, lane {l}");
        }
    }
    // The arm has no lane code: it goes through the lane-by-lane default.
    let arm = Lanewise(Arm2r::new());
    let nominal = arm.params(&arm.nominal_values());
    let p = arm.prepare(&nominal, None);
    let mut written = arm.batch([&p; LANES]);
    let mut moved = nominal;
    moved[0] *= 1.1;
    arm.set_lane_param(&mut written, 3, 0, moved[0]);
    arm.prepare_lane(&mut written, 3, &p);
    let moved = arm.prepare(&moved, None);
    let z = [Lanes::splat(0.1), Lanes::splat(0.7)];
    let (a, b) = (arm.reduced_batch(&written, &z, &z), arm.reduced_batch(&arm.batch([&p, &p, &p, &moved]), &z, &z));
    assert!((0..LANES).all(|l| a.get(l) == b.get(l)));
}

#[test]
fn a_batch_of_one_sample_robots_round_trips() {
    let p = Arm2r::new().params(&Arm2r::new().nominal_values());
    let one = |x: f64| Arm2r::new().reduced_with(&p, &nalgebra::Vector2::new(0.1, x), &nalgebra::Vector2::new(0.2, -x));
    let each: [_; LANES] = std::array::from_fn(|l| one(0.5 + l as f64));
    let batch = ReducedBatch::of(&each);
    for (l, r) in each.iter().enumerate() {
        assert_eq!(batch.get(l), *r);
    }
    let mut cleared = batch;
    cleared.set(2, None);
    assert_eq!(cleared.get(2), None);
    assert_eq!(cleared.get(1), each[1]);
}

/// Matrices that exercise every branch of the factorizations: regular,
/// exactly zero, rank-deficient, and a tiny leading entry that must pivot.
fn awkward(rng: &mut impl Rng, kind: usize) -> Square<f64, 4> {
    let mut a: Square<f64, 4> = std::array::from_fn(|_| std::array::from_fn(|_| normal(rng)));
    match kind % 4 {
        1 => a = [[0.0; 4]; 4],
        2 => a[3] = a[0].map(|x| 2.0 * x),
        3 => a[0][0] = 1e-14,
        _ => {}
    }
    a
}

#[test]
fn batched_factorizations_give_each_lane_its_own_bits() {
    let mut rng = rng::stream(&rng::key(12, Purpose::RandomMatrix), 0, 0);
    for round in 0..100 {
        let each: [Square<f64, 4>; LANES] = std::array::from_fn(|l| awkward(&mut rng, round + l));
        let b: [[f64; 4]; LANES] = std::array::from_fn(|_| std::array::from_fn(|_| normal(&mut rng)));
        let (lu, inverse) = (Lu::of(&square_lanes(&each)), Lu::of(&square_lanes(&each)).inverse_rows());
        let solved = lu.solve_rows(&lanes(&b));
        let (pl_b, u_b) = (lu.pl_times(&lanes(&b)), lu.u_times(&lanes(&b)));
        // Symmetric, and positive definite in some lanes only.
        let spd: [Square<f64, 4>; LANES] = each.map(|a| {
            let m = Matrix4::from_fn(|r, c| a[r][c]);
            rows(&(m * m.transpose() - Matrix4::identity() * 0.5))
        });
        let (chol, positive) = cholesky_rows(&square_lanes(&spd));
        let chol_solved = cholesky_solve_rows(&chol, &lanes(&b));
        for l in 0..LANES {
            let one = Lu::of(&each[l]);
            let (x, regular) = one.solve_rows(&b[l]);
            assert_eq!(solved.1[l], regular, "round {round}, lane {l}");
            assert_eq!(inverse.1[l], regular);
            if regular {
                assert_eq!(solved.0.map(|v| bits(v.0[l])), x.map(bits), "solve, round {round}, lane {l}");
                assert_lane(&inverse.0, l, &one.inverse_rows().0, "inverse");
            }
            assert_eq!(pl_b.map(|v| bits(v.0[l])), one.pl_times(&b[l]).map(bits), "P L b");
            assert_eq!(u_b.map(|v| bits(v.0[l])), one.u_times(&b[l]).map(bits), "U b");
            let (c, ok) = cholesky_rows(&spd[l]);
            assert_eq!(positive[l], ok, "round {round}, lane {l}");
            if ok {
                assert_lane(&chol, l, &c, "Cholesky factor");
                let x = cholesky_solve_rows(&c, &b[l]);
                assert_eq!(chol_solved.map(|v| bits(v.0[l])), x.map(bits), "Cholesky solve");
            }
        }
    }
}

#[test]
fn batched_germs_give_each_lane_its_own_bits() {
    let germ = Germ::<4>::new(Ensemble::Optimal, 0.4);
    let mut rng = rng::stream(&rng::key(13, Purpose::RandomMatrix), 0, 0);
    for _ in 0..100 {
        let factors: [GermFactor<4>; LANES] =
            std::array::from_fn(|_| germ.draw_factor(&mut rng).expect("sigma > 0 draws a germ"));
        let batch = GermFactor::batch(&factors);
        let v: [[f64; 4]; LANES] = std::array::from_fn(|_| std::array::from_fn(|_| normal(&mut rng)));
        let l_each: [Square<f64, 4>; LANES] = std::array::from_fn(|_| {
            let m = Matrix4::from_fn(|_, _| normal(&mut rng));
            rows(&(m * m.transpose() + Matrix4::identity())).map(|r| r.map(f64::abs))
        });
        let applied = batch.apply(&lanes(&v));
        let (congruent, positive) = batch.congruence_cholesky(&square_lanes(&l_each));
        for l in 0..LANES {
            assert_eq!(applied.map(|x| bits(x.0[l])), factors[l].apply(&v[l]).map(bits), "A v, lane {l}");
            let (one, ok) = factors[l].congruence_cholesky(&l_each[l]);
            assert_eq!(positive[l], ok);
            assert_lane(&congruent, l, &one, "sqrt(s) L T");
        }
    }
}

#[test]
fn normals_drawn_in_lockstep_are_each_lanes_own_draws() {
    let key = rng::key(17, Purpose::Parametric);
    let normal = Normal::new();
    let index = [3, 1, 4, 1_000_000];
    let mut streams = rng::streams(&key, index, 9);
    let mut alone = index.map(|i| rng::stream(&key, i, 9));
    // 40000 draws a lane: about 500 leave the lockstep (sliver or tail) in each.
    for draw in 0..40_000 {
        let together = normal.draw_lanes(&mut streams);
        for l in 0..LANES {
            assert_eq!(bits(together[l]), bits(normal.draw(&mut alone[l])), "draw {draw}, lane {l}");
        }
    }
}

#[test]
fn germs_drawn_in_lockstep_are_each_lanes_own_germs() {
    let key = rng::key(15, Purpose::RandomMatrix);
    let basis: [[Lanes; 4]; 4] = std::array::from_fn(|i| std::array::from_fn(|j| Lanes::splat(f64::from(i == j))));
    // Large and small degrees of freedom; the mean-matched germ near its
    // limit has chi-square shapes below one (the boost) and candidates with
    // v <= 0 (which take no uniform).
    let germs =
        [(Ensemble::Optimal, 0.0), (Ensemble::Optimal, 0.1), (Ensemble::Optimal, 0.9), (Ensemble::MeanMatched, 1.25)];
    for (ensemble, sigma) in germs {
        let germ = Germ::<4>::new(ensemble, sigma);
        for step in 0..500 {
            let index = std::array::from_fn(|l| (7 * l) as u64);
            let mut streams = rng::streams(&key, index, step);
            let (mut first, mut second) = (GermFactor::unit_lanes(), GermFactor::unit_lanes());
            germ.draw_lanes(&mut streams, &mut first);
            germ.draw_lanes(&mut streams, &mut second);
            for (l, &i) in index.iter().enumerate() {
                let mut alone = rng::stream(&key, i, step);
                for (batch, what) in [(&first, "first"), (&second, "second")] {
                    let one = germ.draw_factor(&mut alone).unwrap_or_else(GermFactor::unit);
                    for (i, e) in basis.iter().enumerate() {
                        let (a, b) = (batch.apply(e), one.apply(&e.map(|x| x.0[l])));
                        assert_eq!(
                            a.map(|x| bits(x.0[l])),
                            b.map(bits),
                            "{ensemble:?} {sigma}, {what} germ, column {i}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn dispersions_over_lanes_are_the_dispersion_of_the_closing_samples() {
    let mut rng = rng::stream(&rng::key(16, Purpose::Calibration), 0, 0);
    let mut batches = Vec::new();
    for b in 0..25 {
        let each: [Option<Reduced<4>>; LANES] = std::array::from_fn(|l| {
            let m = |rng: &mut rng::Stream| Matrix4::identity() + Matrix4::from_fn(|_, _| 0.1 * normal(rng));
            ((b + l) % 5 != 0).then(|| Reduced {
                m: m(&mut rng),
                c: m(&mut rng),
                e: m(&mut rng),
                g: nalgebra::SVector::zeros(),
            })
        });
        let mut batch = ReducedBatch::of(&each);
        // What a lane that does not close holds must not matter.
        for l in (0..LANES).filter(|&l| !batch.closes[l]) {
            batch.m[0][0].0[l] = f64::NAN;
            batch.e[1][2].0[l] = f64::INFINITY;
        }
        batches.push(batch);
    }
    let closing: Vec<Reduced<4>> = batches.iter().flat_map(|b| (0..LANES).filter_map(|l| b.get(l))).collect();
    assert_eq!(closing.len(), 80);
    let want = [
        dispersion(closing.iter().map(|r| &r.m)),
        dispersion(closing.iter().map(|r| &r.c)),
        dispersion(closing.iter().map(|r| &r.e)),
    ];
    let got = dispersions(&batches);
    for (g, w) in got.iter().zip(want) {
        // The same sums in another order: a few rounding errors of 80 terms apart.
        assert!((g - w).abs() <= 1e-13 * w, "{got:?} vs {want:?}");
    }
    assert_eq!(dispersions::<4>(&[]), [0.0; 3]);
}

#[test]
fn lane_operations_are_the_scalar_operations() {
    let a = Lanes([1.5, -0.0, f64::NAN, 3.0]);
    let b = Lanes([0.25, 2.0, 1.0, f64::INFINITY]);
    for l in 0..LANES {
        let (x, y) = (a.0[l], b.0[l]);
        assert_eq!(bits((a + b).0[l]), bits(x + y));
        assert_eq!(bits((a - b).0[l]), bits(x - y));
        assert_eq!(bits((a * b).0[l]), bits(x * y));
        assert_eq!(bits((a / b).0[l]), bits(x / y));
        assert_eq!(bits(a.sqrt().0[l]), bits(x.sqrt()));
        assert_eq!(bits(a.max(b).0[l]), bits(x.max(y)));
        assert_eq!(a.gt(b)[l], x > y);
        assert_eq!(a.positive()[l], x > 0.0);
        assert_eq!(a.abs_below(2.0)[l], x.abs() < 2.0);
        assert_eq!(bits(Lanes::select(a.gt(b), a, b).0[l]), bits(if x > y { x } else { y }));
        let (s, c) = a.sin_cos();
        assert_eq!((bits(s.0[l]), bits(c.0[l])), (bits(x.sin_cos().0), bits(x.sin_cos().1)));
    }
}

/// The Panda of examples/robots/ as the engine's 7-joint mechanism.
fn panda() -> Box<rmuq::mechanism::Serial<7>> {
    let spec = rmuq::mechanism::urdf::UrdfSpec {
        text: include_str!("../../examples/robots/panda.urdf").into(),
        path: None,
        base_link: None,
        tip_link: None,
        gravity: nalgebra::Vector3::new(0.0, 0.0, -9.81),
        gear: None,
        damping: None,
        locked: Default::default(),
        dispersions: Default::default(),
    };
    match rmuq::mechanism::Urdf::new(spec).expect("the example robot is valid") {
        rmuq::mechanism::Urdf::J7(panda) => panda,
        _ => panic!("the Panda has seven joints"),
    }
}

#[test]
fn a_urdf_robots_batch_gives_each_lane_its_own_bits() {
    let panda = panda();
    let nominal = panda.params(&panda.nominal_values());
    let base = panda.prepare(&nominal, None);
    let mut rng = rng::stream(&rng::key(17, Purpose::Parametric), 0, 0);
    for round in 0..100 {
        // Drawn robots, written into their lanes as the parametric series
        // does; one lane in eight gets a negative mass (not physical).
        let mut written = panda.batch([&base; LANES]);
        let robots: [_; LANES] = std::array::from_fn(|l| {
            let mut p = nominal.clone();
            for (i, std) in panda.std_values().into_iter().enumerate() {
                p[i] += std * normal(&mut rng);
                panda.set_lane_param(&mut written, l, i, p[i]);
            }
            if (round + l) % 8 == 0 {
                p[0] = -1.0;
                panda.set_lane_param(&mut written, l, 0, p[0]);
            }
            panda.prepare_lane(&mut written, l, &base);
            panda.prepare(&p, None)
        });
        let states: [([f64; 7], [f64; 7]); LANES] = std::array::from_fn(|_| {
            (std::array::from_fn(|_| normal(&mut rng)), std::array::from_fn(|_| normal(&mut rng)))
        });
        let (z, zd) = (lanes(&states.map(|s| s.0)), lanes(&states.map(|s| s.1)));
        let batched = panda.batch(robots.each_ref());
        for batch in [panda.reduced_batch(&batched, &z, &zd), panda.reduced_batch(&written, &z, &zd)] {
            for l in 0..LANES {
                let one = panda.reduced_with(&robots[l], &states[l].0.into(), &states[l].1.into());
                assert_eq!(batch.closes[l], one.is_some(), "round {round}, lane {l}");
                assert_eq!(one.is_none(), (round + l) % 8 == 0, "round {round}, lane {l}");
                if let Some(one) = one {
                    assert_lane(&batch.m, l, &rows(&one.m), "M~");
                    assert_lane(&batch.c, l, &rows(&one.c), "C~ + D");
                    assert_lane(&batch.e, l, &rows(&one.e), "E~");
                    for i in 0..7 {
                        assert_eq!(bits(batch.g[i].0[l]), bits(one.g[i]), "g, round {round}, lane {l}, {i}");
                    }
                }
            }
        }
    }
}

/// A URDF robot's metrics of four states at once (one forward pass over the
/// lanes) are each state's own bits, and its input matrix, which the engine
/// works out once per run because `input_is_constant`, is the same at
/// every state and for every drawn robot.
#[test]
fn a_urdf_robots_batched_metrics_and_constant_input_hold_lane_by_lane() {
    let panda = panda();
    let nominal = panda.params(&panda.nominal_values());
    let base = panda.prepare(&nominal, None);
    let end = panda.target(&nominal, &[0.6, 0.2, -0.4, -1.6, 0.3, 1.9, 0.4].into());
    let reference = panda.target(&nominal, &[0.1, -0.3, 0.2, -1.2, 0.0, 1.5, 0.7].into());
    let at_nominal = panda.target(&nominal, &[-0.2, 0.4, 0.1, -2.0, 0.5, 1.1, -0.3].into());
    let targets = Targets { end: &end, reference: &reference, nominal: &at_nominal };
    assert!(panda.input_is_constant());
    let (e_at_rest, _) = panda.input_matrix_batch(&panda.batch([&base; LANES]), &[Lanes::splat(0.0); 7]);
    let mut rng = rng::stream(&rng::key(19, Purpose::Parametric), 0, 0);
    for round in 0..100 {
        // Angles over several turns, so that the sines and cosines leave the first quadrant.
        let states: [[f64; 7]; LANES] = std::array::from_fn(|_| std::array::from_fn(|_| 4.0 * normal(&mut rng)));
        let z = lanes(&states);
        let mut values = [[f64::NAN; 13]; LANES];
        panda.metrics_batch(&nominal, &targets, &z, values.each_mut().map(|v| &mut v[..]));
        for l in 0..LANES {
            let mut one = [0.0; 13];
            panda.metrics(&nominal, &targets, &states[l].into(), &mut one);
            assert_eq!(values[l].map(bits), one.map(bits), "metrics, round {round}, lane {l}");
        }
        let mut p = nominal.clone();
        for (i, std) in panda.std_values().into_iter().enumerate() {
            p[i] += std * normal(&mut rng);
        }
        let drawn = panda.prepare(&p, None);
        let (e, _) = panda.input_matrix_batch(&panda.batch([&drawn; LANES]), &z);
        for l in 0..LANES {
            assert_lane(&e, l, &std::array::from_fn(|r| std::array::from_fn(|c| e_at_rest[r][c].0[l])), "E~");
        }
    }
}

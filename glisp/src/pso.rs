//! Particle swarm minimisation of the acquisition over `[−1, 1]ⁿ` (seeded), with a stall rule
//! and an optional compass-search polish of the best particle.

use crate::PsoSettings;
use rand::Rng;

/// What the search did (data, not an error: hitting the sweep cap is a normal outcome).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PsoReport {
    pub sweeps: usize,
    pub evaluations: usize,
    pub stalled: bool,
}

/// What the swarm minimises: one point at a time, or two in one call.
pub(crate) trait Objective {
    /// Whether [`Objective::values2`] is cheaper than two [`Objective::value`]s (then the
    /// swarm evaluates its particles two at a time).
    const PAIRS: bool = false;

    /// `f(x)`.
    fn value(&mut self, x: &[f64]) -> f64;

    /// `(f(x₁), f(x₂))`, each the value [`Objective::value`] gives; by default one after the
    /// other.
    fn values2(&mut self, x1: &[f64], x2: &[f64]) -> (f64, f64) {
        (self.value(x1), self.value(x2))
    }
}

/// An objective of one point at a time (a closure).
pub(crate) struct OneAtATime<F>(pub F);

impl<F: FnMut(&[f64]) -> f64> Objective for OneAtATime<F> {
    fn value(&mut self, x: &[f64]) -> f64 {
        (self.0)(x)
    }
}

/// `f` as the swarm uses it: NaN counts as `+∞`.
pub(crate) fn sane(v: f64) -> f64 {
    if v.is_nan() {
        f64::INFINITY
    } else {
        v
    }
}

/// One particle's velocity and position update towards its personal best `p` and the swarm
/// best `g`, with the random numbers `r` (`rp, rg` per dimension, in that order).
#[inline(always)]
fn advance(x: &mut [f64], v: &mut [f64], p: &[f64], g: &[f64], r: &[f64], s: &PsoSettings) {
    let (w, cp, cg) = (s.inertia, s.cognitive, s.social);
    for ((((xd, vd), &pd), &gd), rd) in x
        .iter_mut()
        .zip(v.iter_mut())
        .zip(p)
        .zip(g)
        .zip(r.chunks_exact(2))
    {
        let (rp, rg) = (rd[0], rd[1]);
        *vd = w * *vd + cp * rp * (pd - *xd) + cg * rg * (gd - *xd);
        *xd = (*xd + *vd).clamp(-1.0, 1.0);
    }
}

/// Minimises `f` over `[−1, 1]^dim`; returns the best point, its value and a report.
///
/// The particles of a sweep move one after the other, each towards the swarm best as the
/// particles before it left it. Two particles are evaluated in one call of
/// [`Objective::values2`]: the second one's position is computed with the swarm best before
/// the first one's value is known, and computed and evaluated again if the first one
/// improves it, so every position, value, report and random draw is that of one particle
/// at a time (property-tested against it).
pub(crate) fn minimize<O: Objective, R: Rng + Clone>(
    mut f: O,
    dim: usize,
    s: &PsoSettings,
    rng: &mut R,
) -> (Vec<f64>, f64, PsoReport) {
    let np = s.particles;
    let mut evals = 0usize;
    if dim == 0 || np == 0 {
        // Not reached (the bounds have a dimension, validate() asks for 2 particles or more);
        // the one point of a 0-dimensional box.
        evals += 1;
        let fx = sane(f.value(&[]));
        let report = PsoReport {
            sweeps: 0,
            evaluations: evals,
            stalled: false,
        };
        return (Vec::new(), fx, report);
    }
    // Positions, velocities and personal bests, particle after particle (row i at
    // i·dim..(i+1)·dim): the same draws in the same order as one vector per particle.
    let mut x: Vec<f64> = (0..np * dim)
        .map(|_| rng.random_range(-1.0..=1.0))
        .collect();
    let mut v: Vec<f64> = (0..np * dim)
        .map(|_| rng.random_range(-2.0..=2.0))
        .collect();
    let mut p = x.clone();
    let mut fp: Vec<f64> = x
        .chunks_exact(dim)
        .map(|xi| {
            evals += 1;
            sane(f.value(xi))
        })
        .collect();
    let mut gi = 0;
    for i in 1..np {
        if fp[i] < fp[gi] {
            gi = i;
        }
    }
    let mut g = p[gi * dim..(gi + 1) * dim].to_vec();
    let mut fg = fp[gi];
    let mut stall = 0;
    let mut sweeps = 0;
    let mut stalled = false;
    let mut converged = false;
    // The random numbers of the two particles of a pair, and the second one's velocity and
    // position before its move (to move it again from there).
    let (mut r1, mut r2) = (vec![0.0; 2 * dim], vec![0.0; 2 * dim]);
    let (mut x2_old, mut v2_old) = (vec![0.0; dim], vec![0.0; dim]);
    let draw = |r: &mut [f64], rng: &mut R| {
        for q in r.iter_mut() {
            *q = rng.random();
        }
    };
    let row = |i: usize| i * dim..(i + 1) * dim;
    // A personal and swarm best update after particle i's value fx; whether the swarm best
    // moved, and whether the search converged (pyswarm's rule).
    let record = |i: usize,
                  fx: f64,
                  x: &[f64],
                  p: &mut [f64],
                  fp: &mut [f64],
                  g: &mut [f64],
                  fg: &mut f64| {
        let (mut moved, mut done) = (false, false);
        if fx < fp[i] {
            fp[i] = fx;
            p[i * dim..(i + 1) * dim].copy_from_slice(&x[i * dim..(i + 1) * dim]);
            if fx < *fg {
                let gain = *fg - fx;
                *fg = fx;
                g.copy_from_slice(&x[i * dim..(i + 1) * dim]);
                moved = true;
                done = gain <= s.min_improvement;
            }
        }
        (moved, done)
    };
    while sweeps < s.max_iterations {
        sweeps += 1;
        let before = fg;
        let mut i = 0;
        while i < np {
            draw(&mut r1, rng);
            advance(&mut x[row(i)], &mut v[row(i)], &p[row(i)], &g, &r1, s);
            if !O::PAIRS || i + 1 == np {
                evals += 1;
                let fx = sane(f.value(&x[row(i)]));
                if record(i, fx, &x, &mut p, &mut fp, &mut g, &mut fg).1 {
                    converged = true;
                    break;
                }
                i += 1;
                continue;
            }
            // The second particle's draws come after the first one's; if the first one ends
            // the search, the generator goes back to before them.
            let undo = (s.min_improvement > 0.0).then(|| rng.clone());
            let j = i + 1;
            draw(&mut r2, rng);
            x2_old.copy_from_slice(&x[row(j)]);
            v2_old.copy_from_slice(&v[row(j)]);
            advance(&mut x[row(j)], &mut v[row(j)], &p[row(j)], &g, &r2, s);
            let (fi, fj) = f.values2(&x[row(i)], &x[row(j)]);
            evals += 1;
            let (moved, done) = record(i, sane(fi), &x, &mut p, &mut fp, &mut g, &mut fg);
            if done {
                if let Some(r) = undo {
                    *rng = r;
                }
                x[row(j)].copy_from_slice(&x2_old);
                v[row(j)].copy_from_slice(&v2_old);
                converged = true;
                break;
            }
            let fj = if moved {
                // The swarm best moved: the second particle moves from where it was towards
                // the new one.
                x[row(j)].copy_from_slice(&x2_old);
                v[row(j)].copy_from_slice(&v2_old);
                advance(&mut x[row(j)], &mut v[row(j)], &p[row(j)], &g, &r2, s);
                f.value(&x[row(j)])
            } else {
                fj
            };
            evals += 1;
            if record(j, sane(fj), &x, &mut p, &mut fp, &mut g, &mut fg).1 {
                converged = true;
                break;
            }
            i += 2;
        }
        if converged {
            break;
        }
        if before - fg <= s.stall_tolerance {
            stall += 1;
            if stall >= s.stall_iterations {
                stalled = true;
                break;
            }
        } else {
            stall = 0;
        }
    }
    if s.polish {
        let mut step = 0.05;
        let mut trial = g.clone();
        while step > 1e-4 {
            let mut improved = false;
            for d in 0..dim {
                for sign in [1.0, -1.0] {
                    trial.clone_from(&g);
                    trial[d] = (g[d] + sign * step).clamp(-1.0, 1.0);
                    evals += 1;
                    let ft = sane(f.value(&trial));
                    if ft < fg {
                        fg = ft;
                        g.clone_from(&trial);
                        improved = true;
                    }
                }
            }
            if !improved {
                step *= 0.5;
            }
        }
    }
    (
        g,
        fg,
        PsoReport {
            sweeps,
            evaluations: evals,
            stalled,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// The swarm as it was written before the flat arrays (one `Vec` per particle), without
    /// the polish (unchanged, after the search): the reference the flat version is compared
    /// with, bit for bit. A deliberate copy of the old code, kept as the test's oracle.
    fn one_vec_per_particle<F: FnMut(&[f64]) -> f64, R: Rng>(
        mut f: F,
        dim: usize,
        s: &PsoSettings,
        rng: &mut R,
    ) -> (Vec<f64>, f64, PsoReport) {
        let np = s.particles;
        let mut evals = 0usize;
        let mut eval = |x: &[f64], evals: &mut usize| {
            *evals += 1;
            let v = f(x);
            if v.is_nan() {
                f64::INFINITY
            } else {
                v
            }
        };
        let mut x: Vec<Vec<f64>> = (0..np)
            .map(|_| (0..dim).map(|_| rng.random_range(-1.0..=1.0)).collect())
            .collect();
        let mut v: Vec<Vec<f64>> = (0..np)
            .map(|_| (0..dim).map(|_| rng.random_range(-2.0..=2.0)).collect())
            .collect();
        let mut p = x.clone();
        let mut fp: Vec<f64> = x.iter().map(|xi| eval(xi, &mut evals)).collect();
        let mut gi = 0;
        for i in 1..np {
            if fp[i] < fp[gi] {
                gi = i;
            }
        }
        let mut g = p[gi].clone();
        let mut fg = fp[gi];
        let mut stall = 0;
        let mut sweeps = 0;
        let mut stalled = false;
        let mut converged = false;
        while sweeps < s.max_iterations {
            sweeps += 1;
            let before = fg;
            for i in 0..np {
                for d in 0..dim {
                    let rp: f64 = rng.random();
                    let rg: f64 = rng.random();
                    v[i][d] = s.inertia * v[i][d]
                        + s.cognitive * rp * (p[i][d] - x[i][d])
                        + s.social * rg * (g[d] - x[i][d]);
                    x[i][d] = (x[i][d] + v[i][d]).clamp(-1.0, 1.0);
                }
                let fx = eval(&x[i], &mut evals);
                if fx < fp[i] {
                    fp[i] = fx;
                    p[i].clone_from(&x[i]);
                    if fx < fg {
                        let gain = fg - fx;
                        fg = fx;
                        g.clone_from(&x[i]);
                        if gain <= s.min_improvement {
                            converged = true;
                            break;
                        }
                    }
                }
            }
            if converged {
                break;
            }
            if before - fg <= s.stall_tolerance {
                stall += 1;
                if stall >= s.stall_iterations {
                    stalled = true;
                    break;
                }
            } else {
                stall = 0;
            }
        }
        (
            g,
            fg,
            PsoReport {
                sweeps,
                evaluations: evals,
                stalled,
            },
        )
    }

    /// An objective that takes its particles two at a time.
    struct Paired<F>(F);

    impl<F: FnMut(&[f64]) -> f64> Objective for Paired<F> {
        const PAIRS: bool = true;

        fn value(&mut self, x: &[f64]) -> f64 {
            (self.0)(x)
        }

        fn values2(&mut self, x1: &[f64], x2: &[f64]) -> (f64, f64) {
            let a = (self.0)(x1);
            (a, (self.0)(x2))
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 48, ..Default::default() })]
        #[test]
        fn flat_arrays_give_the_same_search_as_one_vector_per_particle(
            seed in proptest::prelude::any::<u64>(),
            dim in 1usize..7,
            particles in 2usize..25,
            min_improvement in proptest::prop_oneof![proptest::prelude::Just(0.0), 1e-6f64..1e-2],
        ) {
            let s = PsoSettings { particles, min_improvement, max_iterations: 60, ..PsoSettings::default() };
            // A multi-modal function, so that the swarm best moves often.
            let f = |x: &[f64]| x.iter().enumerate().map(|(i, v)| (v - 0.1 * i as f64).powi(2) - 0.3 * (7.0 * v).cos()).sum::<f64>();
            let mut r2 = ChaCha8Rng::seed_from_u64(seed);
            let (x2, f2, rep2) = one_vec_per_particle(f, dim, &s, &mut r2);
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            // One particle at a time, and two at a time (speculating on the swarm best).
            for paired in [false, true] {
                let mut r1 = ChaCha8Rng::seed_from_u64(seed);
                let (x1, f1, rep1) = if paired {
                    minimize(Paired(f), dim, &s, &mut r1)
                } else {
                    minimize(OneAtATime(f), dim, &s, &mut r1)
                };
                proptest::prop_assert_eq!(bits(&x1), bits(&x2));
                proptest::prop_assert_eq!(f1.to_bits(), f2.to_bits());
                proptest::prop_assert_eq!(rep1, rep2);
                // The generators are left in the same state (the next ask draws the same
                // numbers).
                proptest::prop_assert_eq!(r1.random::<u64>(), r2.clone().random::<u64>());
            }
        }
    }

    #[test]
    fn finds_the_minimum_of_a_shifted_quadratic() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (x, f, rep) = minimize(
            OneAtATime(|x: &[f64]| (x[0] - 0.3).powi(2) + (x[1] + 0.7).powi(2)),
            2,
            &PsoSettings::default(),
            &mut rng,
        );
        assert!(
            (x[0] - 0.3).abs() < 1e-3 && (x[1] + 0.7).abs() < 1e-3,
            "{x:?}"
        );
        assert!(f < 1e-6);
        assert!(rep.evaluations > rep.sweeps);
    }

    #[test]
    fn min_improvement_stops_at_the_first_small_gain() {
        let f = |x: &[f64]| (x[0] - 0.3).powi(2) + (x[1] + 0.7).powi(2);
        let full = PsoSettings {
            max_iterations: 2000,
            stall_iterations: 2000,
            ..PsoSettings::default()
        };
        let early = PsoSettings {
            min_improvement: 1e-2,
            ..full.clone()
        };
        let (_, f_full, r_full) =
            minimize(OneAtATime(f), 2, &full, &mut ChaCha8Rng::seed_from_u64(5));
        let (_, f_early, r_early) =
            minimize(OneAtATime(f), 2, &early, &mut ChaCha8Rng::seed_from_u64(5));
        // Same random stream up to the stop: the early run is a prefix of the full one.
        assert!(
            r_early.evaluations < r_full.evaluations,
            "{r_early:?} {r_full:?}"
        );
        assert!(!r_early.stalled);
        assert!(f_early >= f_full);
        assert!(f_early < 0.5, "{f_early}");
    }

    #[test]
    fn stays_in_the_box_when_the_minimum_is_outside() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (x, _, _) = minimize(
            OneAtATime(|x: &[f64]| -x[0] - x[1]),
            2,
            &PsoSettings::default(),
            &mut rng,
        );
        assert_eq!(x, vec![1.0, 1.0]);
    }
}

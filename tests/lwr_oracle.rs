//! Locally weighted regression against oracles: exact on exactly linear
//! data, and equal per query to an independent weighted least squares
//! (neighbours by sorting every distance, the augmented least-squares
//! problem solved by nalgebra's SVD) on the peers' KNN fixture data.

use std::path::Path;

use nalgebra::DMatrix;
use tendon_ik::dataset::io::read_csv;
use tendon_ik::learn::lwr::{Kernel, LwrError, LwrParams};
use tendon_ik::learn::{Learner, ParamGuard, Regressor};
use tendon_ik::matrix::RowMatrix;

fn fixture(name: &str) -> tendon_ik::dataset::Table {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/knn")
        .join(name);
    read_csv(&path).unwrap()
}

/// `n` points drawn uniformly in [-1, 1]^d from a generator seeded with `seed`.
fn points(n: usize, d: usize, seed: u64) -> RowMatrix {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let v: Vec<f64> = (0..n * d).map(|_| rng.random_range(-1.0..1.0)).collect();
    RowMatrix::from_vec(n, d, v).unwrap()
}

/// What one query's local fit should give, computed without the library:
/// the prediction (`m` values) and the slopes (`m x d`, row-major).
fn oracle(
    x: &RowMatrix,
    y: &RowMatrix,
    q: &[f64],
    k: usize,
    kernel: Kernel,
    ridge: f64,
    degree: usize,
) -> (Vec<f64>, Vec<f64>) {
    let (d, m) = (x.n_cols(), y.n_cols());
    let mut order: Vec<(f64, usize)> = x
        .rows()
        .enumerate()
        .map(|(i, r)| (r.iter().zip(q).map(|(a, b)| (a - b) * (a - b)).sum(), i))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let nb = &order[..k];
    let h = nb[k - 1].0.sqrt();
    let mut w: Vec<f64> = nb
        .iter()
        .map(|(d2, _)| {
            let r = d2.sqrt() / h;
            match kernel {
                Kernel::Tricube if r < 1.0 => (1.0 - r.powi(3)).powi(3),
                Kernel::Tricube => 0.0,
                Kernel::Gaussian => (-2.0 * r * r).exp(),
            }
        })
        .collect();
    let total: f64 = w.iter().sum();
    if !(h > 0.0 && total > 0.0) {
        w = vec![1.0 / k as f64; k];
    } else {
        w.iter_mut().for_each(|v| *v /= total);
    }
    if degree == 0 {
        let mean = (0..m)
            .map(|j| nb.iter().zip(&w).map(|((_, i), w)| w * y.get(*i, j)).sum())
            .collect();
        return (mean, vec![0.0; m * d]);
    }
    // min |sqrt(W) (Y - [1, X - q] beta)|^2 + lambda s^2 |slopes|^2, with
    // s^2 the weighted variance per input, as one least-squares problem with
    // d penalty rows under the k data rows.
    let xbar: Vec<f64> = (0..d)
        .map(|c| nb.iter().zip(&w).map(|((_, i), w)| w * x.get(*i, c)).sum())
        .collect();
    let s2: f64 = nb
        .iter()
        .zip(&w)
        .map(|((_, i), w)| {
            (0..d)
                .map(|c| w * (x.get(*i, c) - xbar[c]).powi(2))
                .sum::<f64>()
        })
        .sum::<f64>()
        / d as f64;
    let p = d + 1;
    let a = DMatrix::from_fn(k + d, p, |r, c| {
        if r < k {
            let (_, i) = nb[r];
            let s = w[r].sqrt();
            if c == 0 {
                s
            } else {
                s * (x.get(i, c - 1) - q[c - 1])
            }
        } else if c == r - k + 1 {
            (ridge * s2).sqrt()
        } else {
            0.0
        }
    });
    let b = DMatrix::from_fn(k + d, m, |r, j| {
        if r < k {
            w[r].sqrt() * y.get(nb[r].1, j)
        } else {
            0.0
        }
    });
    let beta = a.svd(true, true).solve(&b, 1e-14).unwrap();
    let pred = (0..m).map(|j| beta[(0, j)]).collect();
    let jac = (0..m)
        .flat_map(|j| (0..d).map(move |i| (j, i)))
        .map(|(j, i)| beta[(i + 1, j)])
        .collect();
    (pred, jac)
}

#[test]
fn a_local_line_is_exact_on_exactly_linear_data() {
    let x = points(400, 3, 0);
    // y = A x + c, 3 -> 2.
    let a = [[1.5, -2.0, 0.25], [0.0, 3.0, -1.0]];
    let c = [0.5, -4.0];
    let f = |r: &[f64]| -> Vec<f64> {
        (0..2)
            .map(|j| c[j] + (0..3).map(|i| a[j][i] * r[i]).sum::<f64>())
            .collect()
    };
    let y_rows: Vec<Vec<f64>> = x.rows().map(f).collect();
    let y = RowMatrix::from_rows(2, &y_rows).unwrap();
    let queries = points(50, 3, 17);
    for kernel in [Kernel::Tricube, Kernel::Gaussian] {
        for k in [8, 24, 200] {
            let lwr = LwrParams::new(k)
                .kernel(kernel)
                .ridge(0.0)
                .check()
                .unwrap()
                .fit(&x, &y)
                .unwrap();
            // Inside the data and far outside it: a line extrapolates exactly.
            for q in queries.rows().chain([[3.0, -2.5, 4.0].as_slice()]) {
                let mut out = [0.0; 2];
                lwr.predict_into(q, &mut out);
                let want = f(q);
                let mut jac = [0.0; 6];
                lwr.jacobian_into(q, &mut jac).unwrap();
                for j in 0..2 {
                    assert!(
                        (out[j] - want[j]).abs() < 1e-9,
                        "{kernel:?} k {k} q {q:?}: {out:?} vs {want:?}"
                    );
                    for i in 0..3 {
                        assert!((jac[j * 3 + i] - a[j][i]).abs() < 1e-9, "{jac:?}");
                    }
                }
            }
        }
    }
    // The mean is not a line: degree 0 is not exact, which the test above
    // would not notice if the degree were ignored.
    let mean = LwrParams::new(24)
        .degree(0)
        .check()
        .unwrap()
        .fit(&x, &y)
        .unwrap();
    let mut out = [0.0; 2];
    mean.predict_into(&[3.0, -2.5, 4.0], &mut out);
    assert!((out[0] - f(&[3.0, -2.5, 4.0])[0]).abs() > 1.0, "{out:?}");
}

#[test]
fn every_query_equals_an_independent_weighted_least_squares() {
    let train = fixture("train.csv");
    let x = train.select(&["x0", "x1", "x2"]).unwrap();
    let y = train.select(&["y0", "y1"]).unwrap();
    let queries = fixture("queries.csv").data;
    assert!(queries.n_rows() > 60);
    let mut compared = 0;
    for kernel in [Kernel::Tricube, Kernel::Gaussian] {
        for (k, ridge, degree) in [
            (8, 0.0, 1),
            (24, 1e-3, 1),
            (24, 0.0, 1),
            (60, 0.5, 1),
            (24, 1e-3, 0),
        ] {
            let lwr = LwrParams::new(k)
                .kernel(kernel)
                .ridge(ridge)
                .degree(degree)
                .check()
                .unwrap()
                .fit(&x, &y)
                .unwrap();
            for q in queries.rows() {
                let (want, want_jac) = oracle(&x, &y, q, k, kernel, ridge, degree);
                let (mut out, mut brute) = ([0.0; 2], [0.0; 2]);
                lwr.predict_into(q, &mut out);
                lwr.predict_brute_into(q, &mut brute);
                assert_eq!(out, brute, "tree and scan, query {q:?}");
                for j in 0..2 {
                    assert!(
                        (out[j] - want[j]).abs() <= 1e-9,
                        "{kernel:?} k {k} ridge {ridge} degree {degree} q {q:?}: {} vs {}",
                        out[j],
                        want[j]
                    );
                }
                if degree == 1 {
                    let mut jac = [0.0; 6];
                    lwr.jacobian_into(q, &mut jac).unwrap();
                    for (a, b) in jac.iter().zip(&want_jac) {
                        assert!(
                            (a - b).abs() <= 1e-8 * (1.0 + b.abs()),
                            "{jac:?} vs {want_jac:?}"
                        );
                    }
                }
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 2 * 5 * queries.n_rows());
}

#[test]
fn the_variance_matches_the_noise_of_a_noisy_line() {
    // y = 2 x0 - x1 + noise of standard deviation 0.1 (a fixed sequence of
    // pseudo-random normals from a seeded generator).
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let noise = Normal::new(0.0, 0.1).unwrap();
    let n = 3000;
    let x = points(n, 2, 3);
    let y_of = |r: &[f64]| 2.0 * r[0] - r[1];
    let y: Vec<f64> = x.rows().map(|r| y_of(r) + noise.sample(&mut rng)).collect();
    let y = RowMatrix::from_vec(n, 1, y).unwrap();
    let lwr = LwrParams::new(48).check().unwrap().fit(&x, &y).unwrap();
    let queries = points(400, 2, 91);
    let (mut inside, mut mean_var) = (0, 0.0);
    for q in queries.rows() {
        let (mut out, mut var) = ([0.0], [0.0]);
        lwr.predict_into(q, &mut out);
        assert!(lwr.predict_variance_into(q, &mut var));
        assert!(var[0].is_finite() && var[0] > 0.0);
        let observed = y_of(q) + noise.sample(&mut rng);
        inside += usize::from((observed - out[0]).abs() <= 2.0 * var[0].sqrt());
        mean_var += var[0] / queries.n_rows() as f64;
    }
    // A new observation's variance is the noise's 0.01 and a little more.
    assert!((0.009..0.014).contains(&mean_var), "{mean_var}");
    let covered = inside as f64 / queries.n_rows() as f64;
    assert!((0.9..0.99).contains(&covered), "{covered}");
    // Far outside the data the leverage grows: the variance with it.
    let (mut near, mut far) = ([0.0], [0.0]);
    lwr.predict_variance_into(&[0.0, 0.0], &mut near);
    lwr.predict_variance_into(&[3.0, 3.0], &mut far);
    assert!(far[0] > 10.0 * near[0], "{near:?} {far:?}");
}

#[test]
fn bad_shapes_and_sizes_are_refused_by_name() {
    let x = points(10, 2, 0);
    let y = points(10, 1, 1);
    let e = LwrParams::new(11).check().unwrap().fit(&x, &y).unwrap_err();
    assert_eq!(e, LwrError::TooFewRows { k: 11, n_rows: 10 });
    let lwr = LwrParams::new(4).check().unwrap().fit(&x, &y).unwrap();
    let mut jac = [0.0; 3];
    let e = lwr
        .jacobian_into(&[0.0, 0.0], &mut jac)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("Jacobian buffer") && e.contains("expects 2"),
        "{e}"
    );
    let e = lwr
        .jacobian_into(&[0.0, f64::NAN], &mut jac[..2])
        .unwrap_err()
        .to_string();
    assert!(e.contains("column 1 is NaN"), "{e}");
    let bad = RowMatrix::from_vec(1, 3, vec![0.0; 3]).unwrap();
    assert!(lwr.try_predict_batch(&bad).is_err());
}

#[test]
fn the_file_form_round_trips_to_the_same_predictions() {
    let x = points(200, 3, 0);
    let y = points(200, 2, 5);
    let lwr = LwrParams::new(16)
        .kernel(Kernel::Gaussian)
        .check()
        .unwrap()
        .fit(&x, &y)
        .unwrap();
    let text = serde_json::to_string(&lwr).unwrap();
    let back: tendon_ik::learn::lwr::Lwr = serde_json::from_str(&text).unwrap();
    assert_eq!(back.params(), lwr.params());
    let queries = points(20, 3, 8);
    assert_eq!(back.predict_batch(&queries), lwr.predict_batch(&queries));
    // A file whose parameters fail the check is refused on load.
    let bad = text.replace("\"k\":16", "\"k\":0");
    assert!(serde_json::from_str::<tendon_ik::learn::lwr::Lwr>(&bad).is_err());
}

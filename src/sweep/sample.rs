//! The points of a sweep: a full grid, a list, or a Latin hypercube.
//!
//! Pure functions of the values in the file (and the seed), so a sweep's
//! runs are numbered the same way on every machine: the CLI, the Python
//! package and a distributed sweep all name a run by its index.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

/// `steps` evenly spaced values from `from` to `to`, both included (the
/// last is `to` exactly, not `from + (steps − 1)·Δ` with its round-off).
pub fn linspace(from: f64, to: f64, steps: usize) -> Vec<f64> {
    match steps {
        0 => Vec::new(),
        1 => vec![from],
        _ => {
            let last = (steps - 1) as f64;
            (0..steps)
                .map(|k| {
                    if k + 1 == steps {
                        to
                    } else {
                        from + (to - from) * (k as f64 / last)
                    }
                })
                .collect()
        }
    }
}

/// Every combination of `axes` (the full grid), row-major: the last axis
/// varies fastest, so run `i` of a 2-D grid `n0 × n1` has the values
/// `(axes[0][i / n1], axes[1][i % n1])` — the layout of a heat map with
/// the first quantity down the rows.
pub fn grid(axes: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let total: usize = axes.iter().map(Vec::len).product();
    (0..total)
        .map(|mut i| {
            let mut point = vec![0.0; axes.len()];
            for (j, axis) in axes.iter().enumerate().rev() {
                point[j] = axis[i % axis.len()];
                i /= axis.len();
            }
            point
        })
        .collect()
}

/// The `i`-th entry of every list: run `i` takes `lists[j][i]` for each
/// quantity `j` (the lists have one length, checked by the caller).
pub fn list(lists: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = lists.first().map_or(0, Vec::len);
    (0..n)
        .map(|i| lists.iter().map(|l| l[i]).collect())
        .collect()
}

/// A Latin-hypercube sample of `samples` points in the box `ranges`
/// (`(min, max)` per quantity): each quantity's range is cut into
/// `samples` equal strata and every stratum holds exactly one point, at a
/// uniformly random place within it; the strata are paired across
/// quantities by an independent random permutation per quantity.
///
/// The generator is ChaCha8 seeded with `seed` (value-stable across
/// platforms and versions of `rand_chacha`); per quantity, in file order,
/// it first shuffles the strata and then draws the `samples` offsets.
pub fn latin_hypercube(ranges: &[(f64, f64)], samples: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = samples as f64;
    let columns: Vec<Vec<f64>> = ranges
        .iter()
        .map(|&(min, max)| {
            let mut strata: Vec<usize> = (0..samples).collect();
            strata.shuffle(&mut rng);
            strata
                .into_iter()
                .map(|s| {
                    let u: f64 = rand::Rng::random(&mut rng);
                    (min + (max - min) * ((s as f64 + u) / n)).min(max)
                })
                .collect()
        })
        .collect();
    (0..samples)
        .map(|i| columns.iter().map(|c| c[i]).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linspace_ends_exactly_at_both_ends() {
        assert_eq!(linspace(0.1, 0.3, 3), vec![0.1, 0.2, 0.3]);
        let v = linspace(0.05, 0.5, 10);
        assert_eq!((v[0], v[9], v.len()), (0.05, 0.5, 10));
        assert!((v[1] - 0.1).abs() < 1e-15);
    }

    #[test]
    fn grid_is_row_major() {
        let g = grid(&[vec![1.0, 2.0], vec![10.0, 20.0, 30.0]]);
        assert_eq!(
            g,
            vec![
                vec![1.0, 10.0],
                vec![1.0, 20.0],
                vec![1.0, 30.0],
                vec![2.0, 10.0],
                vec![2.0, 20.0],
                vec![2.0, 30.0],
            ]
        );
    }
}

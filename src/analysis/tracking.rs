//! Mode correlation: the modal assurance criterion (MAC) of complex shapes and an
//! optimal one-to-one assignment (Hungarian method) on a MAC matrix. Used by the
//! Campbell tracker, the critical-speed refinement, the mesh map and the
//! convergence study. No modal solves here.

pub use crate::modal::mac;

use faer::{c64, Mat};
use num_complex::Complex64;

/// MAC of every pair (row from `a`, column from `b`), by one complex matrix product
/// AᴴB of the shapes (the tracker's score matrix). Shapes of another length than the
/// first of `a` score 0.
pub fn mac_matrix(a: &[&[Complex64]], b: &[&[Complex64]]) -> Vec<Vec<f64>> {
    let n = a
        .iter()
        .chain(b.iter())
        .map(|s| s.len())
        .find(|&l| l > 0)
        .unwrap_or(0);
    let usable = |s: &[Complex64]| s.len() == n && n > 0;
    let stack = |shapes: &[&[Complex64]]| {
        Mat::<c64>::from_fn(n, shapes.len(), |i, j| {
            if usable(shapes[j]) {
                shapes[j][i]
            } else {
                c64::new(0.0, 0.0)
            }
        })
    };
    let (ma, mb) = (stack(a), stack(b));
    let ab = ma.adjoint() * &mb;
    let norm2 = |m: &Mat<c64>, j: usize| (0..n).map(|i| m[(i, j)].norm_sqr()).sum::<f64>();
    let na: Vec<f64> = (0..a.len()).map(|j| norm2(&ma, j)).collect();
    let nb: Vec<f64> = (0..b.len()).map(|j| norm2(&mb, j)).collect();
    (0..a.len())
        .map(|r| {
            (0..b.len())
                .map(|c| {
                    if na[r] > 0.0 && nb[c] > 0.0 {
                        (ab[(r, c)].norm_sqr() / (na[r] * nb[c])).clamp(0.0, 1.0)
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect()
}

/// Assignment of rows to columns maximising the total score (each row and column used
/// at most once), by the Hungarian method on cost = −score (Kuhn 1955, the O(n²m)
/// potentials form). `score[r][c]`; rows may outnumber columns and vice versa. Pairs
/// scoring below `min_score` are left unassigned afterwards.
pub fn assign(score: &[Vec<f64>], min_score: f64) -> Vec<Option<usize>> {
    let rows = score.len();
    let cols = score.first().map_or(0, Vec::len);
    if rows == 0 || cols == 0 {
        return vec![None; rows];
    }
    let transposed = rows > cols;
    let (n, m) = if transposed {
        (cols, rows)
    } else {
        (rows, cols)
    };
    let cost = |i: usize, j: usize| -> f64 {
        let s = if transposed { score[j][i] } else { score[i][j] };
        if s.is_finite() {
            -s
        } else {
            0.0
        }
    };
    // 1-based arrays as in the classic formulation; p[j] = row assigned to column j.
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; m + 1];
    let mut p = vec![0usize; m + 1];
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0usize;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0usize;
            for j in 1..=m {
                if !used[j] {
                    let cur = cost(i0 - 1, j - 1) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if j0 == 0 || p[j0] == 0 {
                break;
            }
        }
        while j0 != 0 {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
        }
    }
    let mut out = vec![None; rows];
    for (j, &row) in p.iter().enumerate().skip(1) {
        if row != 0 {
            let (r, c) = if transposed {
                (j - 1, row - 1)
            } else {
                (row - 1, j - 1)
            };
            if score[r][c] >= min_score {
                out[r] = Some(c);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_complex::Complex64;

    #[test]
    fn mac_of_parallel_and_orthogonal_shapes() {
        let a = vec![Complex64::new(1.0, 0.0), Complex64::new(0.0, 1.0)];
        let b: Vec<_> = a.iter().map(|x| x * Complex64::new(0.3, -2.0)).collect();
        let c = vec![Complex64::new(1.0, 0.0), Complex64::new(0.0, -1.0)];
        assert!((mac(&a, &b) - 1.0).abs() < 1e-12);
        assert!(mac(&a, &c) < 1e-12); // forward vs backward circular orbit
    }

    #[test]
    fn assignment_beats_greedy() {
        // Greedy takes (0,0)=0.9 then (1,1)=0.1: total 1.0; optimum (0,1)+(1,0) = 1.6.
        let s = vec![vec![0.9, 0.8], vec![0.8, 0.1]];
        assert_eq!(assign(&s, 0.0), vec![Some(1), Some(0)]);
        let tall = vec![vec![0.2], vec![0.7], vec![0.5]];
        assert_eq!(assign(&tall, 0.0), vec![None, Some(0), None]);
        let wide = vec![vec![0.2, 0.9, 0.1]];
        assert_eq!(assign(&wide, 0.95), vec![None]);
    }
}

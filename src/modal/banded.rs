//! Banded LU of P(λ) = K + λD + λ²M on a reverse Cuthill–McKee ordering of the pattern.
//!
//! A rotor model's matrices are shaft elements (each node coupled to its neighbours)
//! plus a few bearings and mesh couplings, so in a breadth-first order from one end of
//! the train every DOF couples only with DOFs a few nodes away: a band of a few dozen.
//! On such a band, Gaussian elimination with partial pivoting (LAPACK's `gbtf2`
//! scheme) needs no symbolic work at factorisation time and runs its inner loops over
//! contiguous columns, where a general sparse LU (faer's simplicial one) spends most
//! of its time finding each column's reach: at 252 DOF (the 42-node rig) its numeric
//! LU of P(σ) takes ≈ 0.5 ms, the band's a fraction of it, with the same pivoting
//! rule, so the same backward stability as a dense LU with partial pivoting.
//!
//! Owns [`BandPlan`] (the ordering, bandwidths and where each pattern entry lands,
//! made once per pattern) and [`BandLu`] (one numeric factorisation and its solves).
//! [`super::sparse`] decides when a pattern's band is narrow enough to use it.

use crate::fem::SparsePattern;
use num_complex::Complex64;
use std::cell::RefCell;
use std::collections::VecDeque;
use std::sync::Arc;

thread_local! {
    /// The band of the factorisation in progress (real and imaginary parts), kept per
    /// thread: at 252 DOF it is ≈ 350 kB, and a fresh allocation of that size per
    /// factorisation costs page faults comparable to the elimination itself.
    static BAND_SCRATCH: RefCell<(Vec<f64>, Vec<f64>)> = const { RefCell::new((Vec::new(), Vec::new())) };
}

/// A pattern's band: the reverse Cuthill–McKee order and the bandwidths in it.
#[derive(Debug)]
pub(crate) struct BandPlan {
    n: usize,
    /// Position k of the band order holds DOF `order[k]` of the pattern.
    order: Vec<usize>,
    /// Sub-diagonals of the permuted matrix (its lower bandwidth).
    lower: usize,
    /// Super-diagonals of the permuted matrix before pivoting.
    upper: usize,
    /// Where pattern entry q lands in the band storage.
    slot: Vec<usize>,
}

impl BandPlan {
    /// The reverse Cuthill–McKee ordering of `pattern` (its structure symmetrised) and
    /// the band it gives.
    pub fn of(pattern: &SparsePattern) -> BandPlan {
        let n = pattern.n;
        let order = reverse_cuthill_mckee(pattern);
        let mut position = vec![0usize; n];
        for (k, &dof) in order.iter().enumerate() {
            position[dof] = k;
        }
        let (mut lower, mut upper) = (0usize, 0usize);
        for j in 0..n {
            for &i in &pattern.row_idx[pattern.col_ptr[j]..pattern.col_ptr[j + 1]] {
                let (r, c) = (position[i], position[j]);
                lower = lower.max(r.saturating_sub(c));
                upper = upper.max(c.saturating_sub(r));
            }
        }
        let mut plan = BandPlan {
            n,
            order,
            lower,
            upper,
            slot: Vec::with_capacity(pattern.row_idx.len()),
        };
        for j in 0..n {
            for &i in &pattern.row_idx[pattern.col_ptr[j]..pattern.col_ptr[j + 1]] {
                let s = plan.index(position[i], position[j]);
                plan.slot.push(s);
            }
        }
        plan
    }

    /// Lower and upper bandwidths of the ordered pattern.
    pub fn bandwidths(&self) -> (usize, usize) {
        (self.lower, self.upper)
    }

    /// Super-diagonals of U: pivoting moves rows up by at most `lower`.
    fn u_width(&self) -> usize {
        self.lower + self.upper
    }

    /// Rows stored per column: U's band, the diagonal and L's.
    fn column_len(&self) -> usize {
        self.u_width() + self.lower + 1
    }

    /// Storage index of entry (r, c) of the ordered matrix, r − c ∈ [−u_width, lower].
    fn index(&self, r: usize, c: usize) -> usize {
        c * self.column_len() + self.u_width() + r - c
    }

    /// LU of P(λ) = K + λD + λ²M with `stiffness`, `damping`, `mass` the values on the
    /// pattern; `None` when a pivot column is exactly zero (P(λ) singular).
    pub fn factor_quadratic(
        self: &Arc<Self>,
        lambda: Complex64,
        stiffness: &[f64],
        damping: &[f64],
        mass: &[f64],
    ) -> Option<BandLu> {
        BAND_SCRATCH.with_borrow_mut(|(re, im)| {
            let len = self.n * self.column_len();
            re.clear();
            re.resize(len, 0.0);
            im.clear();
            im.resize(len, 0.0);
            let l2 = lambda * lambda;
            for (q, &s) in self.slot.iter().enumerate() {
                let v = stiffness[q] + lambda * damping[q] + l2 * mass[q];
                (re[s], im[s]) = (v.re, v.im);
            }
            BandLu::factor(Arc::clone(self), re, im)
        })
    }
}

/// The reverse Cuthill–McKee order of the symmetrised structure of `pattern`: a
/// breadth-first search from a pseudo-peripheral DOF of each connected part,
/// neighbours taken by increasing degree, the whole order reversed.
fn reverse_cuthill_mckee(pattern: &SparsePattern) -> Vec<usize> {
    let n = pattern.n;
    let mut neighbours: Vec<Vec<usize>> = vec![Vec::new(); n];
    for j in 0..n {
        for &i in &pattern.row_idx[pattern.col_ptr[j]..pattern.col_ptr[j + 1]] {
            if i != j {
                neighbours[i].push(j);
                neighbours[j].push(i);
            }
        }
    }
    for list in &mut neighbours {
        list.sort_unstable();
        list.dedup();
    }
    let degree: Vec<usize> = neighbours.iter().map(Vec::len).collect();
    for list in &mut neighbours {
        list.sort_by_key(|&v| (degree[v], v));
    }
    let mut placed = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut level = vec![usize::MAX; n];
    while order.len() < n {
        // The unplaced DOF of least degree, then George and Liu's search for a
        // pseudo-peripheral one in its part: restart from the least-degree DOF of the
        // last level while the eccentricity grows.
        let Some(mut start) = (0..n)
            .filter(|&v| !placed[v])
            .min_by_key(|&v| (degree[v], v))
        else {
            break;
        };
        let mut depth = levels(&neighbours, &placed, start, &mut level).1;
        loop {
            let (last, _) = levels(&neighbours, &placed, start, &mut level);
            let candidate = last
                .into_iter()
                .min_by_key(|&v| (degree[v], v))
                .unwrap_or(start);
            let (_, d) = levels(&neighbours, &placed, candidate, &mut level);
            if d > depth {
                depth = d;
                start = candidate;
            } else {
                break;
            }
        }
        let mut queue = VecDeque::from([start]);
        placed[start] = true;
        while let Some(v) = queue.pop_front() {
            order.push(v);
            for &w in &neighbours[v] {
                if !placed[w] {
                    placed[w] = true;
                    queue.push_back(w);
                }
            }
        }
    }
    order.reverse();
    order
}

/// Breadth-first levels from `start` over the unplaced DOFs: the last level's DOFs
/// and the number of levels. `level` is scratch (reset for the DOFs reached).
fn levels(
    neighbours: &[Vec<usize>],
    placed: &[bool],
    start: usize,
    level: &mut [usize],
) -> (Vec<usize>, usize) {
    let mut reached = vec![start];
    level[start] = 0;
    let mut head = 0;
    while head < reached.len() {
        let v = reached[head];
        head += 1;
        for &w in &neighbours[v] {
            if !placed[w] && level[w] == usize::MAX {
                level[w] = level[v] + 1;
                reached.push(w);
            }
        }
    }
    let depth = reached.last().map_or(0, |&v| level[v]);
    let last = reached
        .iter()
        .copied()
        .filter(|&v| level[v] == depth)
        .collect();
    for &v in &reached {
        level[v] = usize::MAX;
    }
    (last, depth + 1)
}

/// One numeric banded LU with partial pivoting: P A = L U in the plan's order.
///
/// Factored in band storage with real and imaginary parts apart (the elimination's
/// inner loops are then plain real multiply-adds over contiguous slices, which the
/// compiler vectorises; on interleaved complex numbers it does not), then kept as the
/// profile of each column of L and U, packed one column after the other: a reverse
/// Cuthill–McKee order leaves much of the band outside the columns' profiles, and a
/// continuation holds one factor per tracked root, so its solves stream the factors
/// from memory, not cache.
#[derive(Debug)]
pub(crate) struct BandLu {
    plan: Arc<BandPlan>,
    /// Row interchanged with row k at step k.
    pivots: Vec<usize>,
    /// U's diagonal.
    diagonal: Vec<Complex64>,
    /// Column j of L: multipliers of rows j+1..j+1+(l_ptr[j+1]−l_ptr[j]).
    l_ptr: Vec<usize>,
    l_re: Vec<f64>,
    l_im: Vec<f64>,
    /// Column j of U above the diagonal: rows u_first[j]..j.
    u_ptr: Vec<usize>,
    u_first: Vec<usize>,
    u_re: Vec<f64>,
    u_im: Vec<f64>,
}

/// y ← y − a·x on split complex slices of equal length.
#[inline(always)]
fn axpy_neg(yr: &mut [f64], yi: &mut [f64], xr: &[f64], xi: &[f64], a: Complex64) {
    for (((yr, yi), &xr), &xi) in yr.iter_mut().zip(yi.iter_mut()).zip(xr).zip(xi) {
        *yr -= a.re * xr - a.im * xi;
        *yi -= a.re * xi + a.im * xr;
    }
}

/// Σ x·y (no conjugate) of split complex slices.
#[inline(always)]
fn dot(xr: &[f64], xi: &[f64], yr: &[f64], yi: &[f64]) -> Complex64 {
    let (mut re, mut im) = (0.0, 0.0);
    for (((&xr, &xi), &yr), &yi) in xr.iter().zip(xi).zip(yr).zip(yi) {
        re += xr * yr - xi * yi;
        im += xr * yi + xi * yr;
    }
    Complex64::new(re, im)
}

impl BandLu {
    /// Gaussian elimination with partial pivoting on the band `re` + i·`im` (the
    /// plan's storage), then the factors packed by column profile.
    fn factor(plan: Arc<BandPlan>, re: &mut [f64], im: &mut [f64]) -> Option<BandLu> {
        let n = plan.n;
        let (kl, ku) = (plan.lower, plan.u_width());
        let ld = plan.column_len();
        let mut pivots = Vec::with_capacity(n);
        let at = |r: usize, c: usize| c * ld + ku + r - c;
        for j in 0..n {
            let last = (j + kl).min(n - 1);
            let (top, bottom) = (at(j, j), at(last, j));
            let mut offset = 0;
            let mut best = -1.0f64;
            for (k, (r, i)) in re[top..=bottom].iter().zip(&im[top..=bottom]).enumerate() {
                let size = r.abs() + i.abs();
                if size > best {
                    (offset, best) = (k, size);
                }
            }
            if best <= 0.0 || !best.is_finite() {
                return None;
            }
            let p = j + offset;
            pivots.push(p);
            let right = (j + ku).min(n - 1);
            if p != j {
                for c in j..=right {
                    re.swap(at(j, c), at(p, c));
                    im.swap(at(j, c), at(p, c));
                }
            }
            if last == j {
                continue;
            }
            let inverse = Complex64::new(1.0, 0.0) / Complex64::new(re[top], im[top]);
            for q in top + 1..=bottom {
                let v = Complex64::new(re[q], im[q]) * inverse;
                (re[q], im[q]) = (v.re, v.im);
            }
            // Rank-one update of the rows below j in columns j+1..=right: column c's
            // rows j+1..=last follow each other in the storage, as do column j's.
            let split = (j + 1) * ld;
            let (mr, rest_r) = re.split_at_mut(split);
            let (mi, rest_i) = im.split_at_mut(split);
            let (mr, mi) = (&mr[top + 1..=bottom], &mi[top + 1..=bottom]);
            for c in j + 1..=right {
                let pivot_row = at(j, c) - split;
                let a = Complex64::new(rest_r[pivot_row], rest_i[pivot_row]);
                if a == Complex64::new(0.0, 0.0) {
                    continue;
                }
                let start = pivot_row + 1;
                let end = start + mr.len();
                axpy_neg(&mut rest_r[start..end], &mut rest_i[start..end], mr, mi, a);
            }
        }
        let zero = |q: usize| re[q] == 0.0 && im[q] == 0.0;
        let mut lu = BandLu {
            plan: Arc::clone(&plan),
            pivots,
            diagonal: (0..n)
                .map(|j| Complex64::new(re[at(j, j)], im[at(j, j)]))
                .collect(),
            l_ptr: Vec::with_capacity(n + 1),
            l_re: Vec::new(),
            l_im: Vec::new(),
            u_ptr: Vec::with_capacity(n + 1),
            u_first: Vec::with_capacity(n),
            u_re: Vec::new(),
            u_im: Vec::new(),
        };
        lu.l_ptr.push(0);
        lu.u_ptr.push(0);
        for j in 0..n {
            let last = (j + kl).min(n - 1);
            let end = (j + 1..=last)
                .rev()
                .find(|&r| !zero(at(r, j)))
                .map_or(j + 1, |r| r + 1);
            if end > j + 1 {
                lu.l_re.extend_from_slice(&re[at(j + 1, j)..at(end, j)]);
                lu.l_im.extend_from_slice(&im[at(j + 1, j)..at(end, j)]);
            }
            lu.l_ptr.push(lu.l_re.len());
            let first = (j.saturating_sub(ku)..j)
                .find(|&r| !zero(at(r, j)))
                .unwrap_or(j);
            lu.u_re.extend_from_slice(&re[at(first, j)..at(j, j)]);
            lu.u_im.extend_from_slice(&im[at(first, j)..at(j, j)]);
            lu.u_first.push(first);
            lu.u_ptr.push(lu.u_re.len());
        }
        Some(lu)
    }

    /// x ← A⁻¹ x, x in the pattern's DOF order.
    pub fn solve_in_place(&self, x: &mut [Complex64]) {
        pulp::Arch::new().dispatch(
            #[inline(always)]
            || self.solve_here(x),
        )
    }

    /// x ← A⁻ᵀ x (the transpose, not the adjoint), x in the pattern's DOF order.
    pub fn solve_transpose_in_place(&self, x: &mut [Complex64]) {
        pulp::Arch::new().dispatch(
            #[inline(always)]
            || self.solve_transpose_here(x),
        )
    }

    /// x in the band order, real and imaginary parts apart.
    #[inline(always)]
    fn gather(&self, x: &[Complex64]) -> (Vec<f64>, Vec<f64>) {
        let order = &self.plan.order;
        (
            order.iter().map(|&dof| x[dof].re).collect(),
            order.iter().map(|&dof| x[dof].im).collect(),
        )
    }

    /// [`BandLu::gather`] undone.
    #[inline(always)]
    fn scatter(&self, yr: &[f64], yi: &[f64], x: &mut [Complex64]) {
        for (k, &dof) in self.plan.order.iter().enumerate() {
            x[dof] = Complex64::new(yr[k], yi[k]);
        }
    }

    #[inline(always)]
    fn solve_here(&self, x: &mut [Complex64]) {
        let n = self.plan.n;
        let (mut yr, mut yi) = self.gather(x);
        // L: the interchanges and multipliers of each step, in order.
        for j in 0..n {
            let p = self.pivots[j];
            if p != j {
                yr.swap(j, p);
                yi.swap(j, p);
            }
            let (start, end) = (self.l_ptr[j], self.l_ptr[j + 1]);
            let a = Complex64::new(yr[j], yi[j]);
            if end > start && a != Complex64::new(0.0, 0.0) {
                let rows = j + 1..j + 1 + end - start;
                axpy_neg(
                    &mut yr[rows.clone()],
                    &mut yi[rows],
                    &self.l_re[start..end],
                    &self.l_im[start..end],
                    a,
                );
            }
        }
        // U, backwards.
        for j in (0..n).rev() {
            let a = Complex64::new(yr[j], yi[j]) / self.diagonal[j];
            (yr[j], yi[j]) = (a.re, a.im);
            let (start, end) = (self.u_ptr[j], self.u_ptr[j + 1]);
            if end > start && a != Complex64::new(0.0, 0.0) {
                let first = self.u_first[j];
                axpy_neg(
                    &mut yr[first..j],
                    &mut yi[first..j],
                    &self.u_re[start..end],
                    &self.u_im[start..end],
                    a,
                );
            }
        }
        self.scatter(&yr, &yi, x);
    }

    #[inline(always)]
    fn solve_transpose_here(&self, x: &mut [Complex64]) {
        let n = self.plan.n;
        let (mut yr, mut yi) = self.gather(x);
        // Aᵀ = Uᵀ Lᵀ P: Uᵀ forwards (column j of U is row j of Uᵀ) …
        for j in 0..n {
            let (start, end) = (self.u_ptr[j], self.u_ptr[j + 1]);
            let first = self.u_first[j];
            let s = dot(
                &yr[first..j],
                &yi[first..j],
                &self.u_re[start..end],
                &self.u_im[start..end],
            );
            let v = (Complex64::new(yr[j], yi[j]) - s) / self.diagonal[j];
            (yr[j], yi[j]) = (v.re, v.im);
        }
        // … then Lᵀ backwards with the interchanges undone in reverse.
        for j in (0..n).rev() {
            let (start, end) = (self.l_ptr[j], self.l_ptr[j + 1]);
            if end > start {
                let rows = j + 1..j + 1 + end - start;
                let s = dot(
                    &yr[rows.clone()],
                    &yi[rows],
                    &self.l_re[start..end],
                    &self.l_im[start..end],
                );
                yr[j] -= s.re;
                yi[j] -= s.im;
            }
            let p = self.pivots[j];
            if p != j {
                yr.swap(j, p);
                yi.swap(j, p);
            }
        }
        self.scatter(&yr, &yi, x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pattern from dense entries (all (i, j) with a nonzero value), CSC.
    fn pattern_of(a: &[Vec<f64>]) -> (SparsePattern, Vec<f64>) {
        let n = a.len();
        let (mut col_ptr, mut row_idx, mut values) = (vec![0], Vec::new(), Vec::new());
        for j in 0..n {
            for (i, row) in a.iter().enumerate() {
                if row[j] != 0.0 {
                    row_idx.push(i);
                    values.push(row[j]);
                }
            }
            col_ptr.push(row_idx.len());
        }
        (
            SparsePattern {
                n,
                node_dof_count: n,
                col_ptr,
                row_idx,
            },
            values,
        )
    }

    /// A scrambled chain with a long-range coupling and a second part: a band once
    /// ordered, none in the given order.
    fn test_matrix(n: usize) -> Vec<Vec<f64>> {
        let scramble = |i: usize| (i * 7 + 3) % n;
        let mut a = vec![vec![0.0; n]; n];
        for i in 0..n {
            a[scramble(i)][scramble(i)] = 0.5 + (i as f64 * 0.37).sin().abs();
            if i + 1 < n && i != n / 2 {
                a[scramble(i)][scramble(i + 1)] = 1.0 + 0.1 * i as f64;
                a[scramble(i + 1)][scramble(i)] = -0.7 + 0.05 * i as f64;
            }
            if i + 3 < n && i % 4 == 0 {
                a[scramble(i)][scramble(i + 3)] = 2.5;
                a[scramble(i + 3)][scramble(i)] = 0.3;
            }
        }
        a
    }

    fn apply(
        a: &[Vec<f64>],
        b: &[Vec<f64>],
        c: &[Vec<f64>],
        lambda: Complex64,
        x: &[Complex64],
        transpose: bool,
    ) -> Vec<Complex64> {
        let n = a.len();
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let (r, s) = if transpose { (j, i) } else { (i, j) };
                        (a[r][s] + lambda * b[r][s] + lambda * lambda * c[r][s]) * x[j]
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn ordering_gives_a_narrow_band_and_solves_match_the_matrix() {
        let n = 41;
        let k = test_matrix(n);
        // D and M on the same pattern, other values (the pivots move: entries of
        // comparable size on and off the diagonal).
        let d: Vec<Vec<f64>> = k
            .iter()
            .map(|r| {
                r.iter()
                    .map(|v| if *v != 0.0 { 0.3 * v.cos() } else { 0.0 })
                    .collect()
            })
            .collect();
        let m: Vec<Vec<f64>> = k
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r.iter()
                    .enumerate()
                    .map(|(j, v)| {
                        if *v != 0.0 {
                            if i == j {
                                0.02
                            } else {
                                0.001
                            }
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect();
        let (pattern, kv) = pattern_of(&k);
        let entries: Vec<(usize, usize)> = (0..n)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .filter(|&(i, j)| k[i][j] != 0.0)
            .collect();
        let dv: Vec<f64> = entries.iter().map(|&(i, j)| d[i][j]).collect();
        let mv: Vec<f64> = entries.iter().map(|&(i, j)| m[i][j]).collect();
        let plan = Arc::new(BandPlan::of(&pattern));
        let (lower, upper) = plan.bandwidths();
        // The chain with steps of 3 orders to a band of a few; scrambled, it spans n.
        assert!(lower <= 6 && upper <= 6, "band {lower}/{upper}");
        let lambda = Complex64::new(-0.4, 2.3);
        let lu = plan
            .factor_quadratic(lambda, &kv, &dv, &mv)
            .expect("regular");
        let x: Vec<Complex64> = (0..n)
            .map(|i| Complex64::new((i as f64).cos(), 0.1 * i as f64))
            .collect();
        for transpose in [false, true] {
            let mut b = apply(&k, &d, &m, lambda, &x, transpose);
            if transpose {
                lu.solve_transpose_in_place(&mut b);
            } else {
                lu.solve_in_place(&mut b);
            }
            // Against the dense LU with partial pivoting of the same system: the same
            // elimination rule, so the same accuracy on an ill-conditioned matrix.
            let dense = nalgebra::DMatrix::<Complex64>::from_fn(n, n, |i, j| {
                let (r, s) = if transpose { (j, i) } else { (i, j) };
                k[r][s] + lambda * d[r][s] + lambda * lambda * m[r][s]
            });
            let rhs = nalgebra::DVector::from_vec(apply(&k, &d, &m, lambda, &x, transpose));
            let reference = dense.lu().solve(&rhs).expect("regular");
            let error = b
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            let dense_error = reference
                .iter()
                .zip(&x)
                .map(|(a, b)| (a - b).norm())
                .fold(0.0, f64::max);
            assert!(
                error <= 10.0 * dense_error.max(1e-14),
                "transpose {transpose}: error {error}, dense LU {dense_error}"
            );
        }
    }

    #[test]
    fn a_singular_matrix_is_refused() {
        let a = vec![
            vec![1.0, 2.0, 0.0],
            vec![2.0, 4.0, 0.0],
            vec![0.0, 0.0, 1.0],
        ];
        let (pattern, values) = pattern_of(&a);
        let zeros = vec![0.0; values.len()];
        let plan = Arc::new(BandPlan::of(&pattern));
        assert!(plan
            .factor_quadratic(Complex64::new(0.0, 0.0), &values, &zeros, &zeros)
            .is_none());
    }
}

//! Envelope (skyline) LDLᵀ factorisation of a symmetric matrix, for the KKT systems of the
//! direct stage.
//!
//! A symmetric `n × n` matrix `K` is stored by rows of its lower triangle: row `i` holds the
//! columns `fᵢ ..= i`, where `fᵢ` is the first structural non-zero of the row (its
//! *envelope*). With static pivots, `K = L D Lᵀ` has its fill inside the envelope, so the
//! storage of `L` is that of `K`: the symbolic analysis is the envelope itself, computed once
//! per sparsity pattern. The factorisation by rows computes, for `j < i`,
//!
//! `uᵢⱼ = kᵢⱼ - Σ_{k = max(fᵢ, fⱼ)}^{j-1} uᵢₖ lⱼₖ`,   `lᵢⱼ = uᵢⱼ / dⱼ`,   `dᵢ = kᵢᵢ - Σₖ uᵢₖ lᵢₖ`,
//!
//! with `uᵢₖ = lᵢₖ dₖ`: every inner product runs over contiguous memory. Its cost is about
//! `Σᵢ wᵢ²` for row widths `wᵢ = i - fᵢ` (a banded matrix of bandwidth b: `n b²`), and a dense
//! last row adds only `Σᵢ wᵢ` — which is why the final time T of the transcription, coupled to
//! every stage, is ordered last.
//!
//! The pivots are static: 1 × 1, or 2 × 2 blocks on the pairs of rows the caller names
//! ([`Envelope::with_pairs`]), chosen with the sparsity pattern before any value is known; no
//! row is exchanged at factorisation time, so the fill stays inside the envelope. 1 × 1
//! pivots are safe for quasi-definite matrices `[H + δ I, Jᵀ; J, -δ I]` with `H + δ I`
//! positive definite (every symmetric ordering factorises), and for a KKT matrix whose reduced
//! Hessian is positive definite they work in practice when the primal and dual diagonals are
//! regularised; a 2 × 2 block takes a pair whose diagonal entries may vanish (a defect's
//! multiplier and the state its row couples to, in the direct stage's stage order). By
//! Sylvester's law of inertia the signs of the eigenvalues of `D`'s blocks are the inertia of
//! `K` whatever the ordering, which is how a caller certifies that the reduced Hessian is
//! positive definite (as many negative eigenvalues as constraints).

use thiserror::Error;

/// The factorisation met a pivot it cannot divide by.
#[derive(Clone, Copy, Debug, Error, PartialEq)]
pub enum LdlError {
    /// A pivot is zero or smaller than the threshold relative to its row.
    #[error("zero pivot {value:e} at row {index} of the KKT matrix")]
    ZeroPivot {
        /// Row of the pivot.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A pivot is not finite (a non-finite entry, or overflow).
    #[error("non-finite pivot at row {index} of the KKT matrix")]
    NonFinitePivot {
        /// Row of the pivot.
        index: usize,
    },
}

/// The inertia of a factorised matrix: how many pivots of each sign.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Inertia {
    /// Positive pivots.
    pub positive: usize,
    /// Negative pivots.
    pub negative: usize,
}

/// The envelope of a symmetric sparsity pattern: where each row of the lower triangle starts
/// and where it is stored.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Envelope {
    first: Vec<usize>,
    start: Vec<usize>,
    len: usize,
    /// `pair[i]`: rows `i - 1` and `i` share a 2 × 2 pivot.
    pair: Vec<bool>,
}

impl Envelope {
    /// The envelope of the entries `(row, col)` of an `n × n` symmetric matrix (either
    /// triangle; the diagonal is always included).
    pub fn new(n: usize, entries: &[(usize, usize)]) -> Envelope {
        Envelope::with_pairs(n, entries, &[])
    }

    /// The same with 2 × 2 pivots: `pair[i]` says that rows `i - 1` and `i` are factorised
    /// as one block (a shorter `pair` means no more pairs). A row's envelope then never
    /// starts at the second row of a pair (the block's inverse fills its partner's column).
    pub fn with_pairs(n: usize, entries: &[(usize, usize)], pair: &[bool]) -> Envelope {
        let mut first: Vec<usize> = (0..n).collect();
        for &(r, c) in entries {
            let (hi, lo) = if r >= c { (r, c) } else { (c, r) };
            debug_assert!(hi < n, "entry ({r}, {c}) outside {n}×{n}");
            first[hi] = first[hi].min(lo);
        }
        let pair: Vec<bool> = (0..n)
            .map(|i| i > 0 && pair.get(i).copied().unwrap_or(false))
            .collect();
        for i in 0..n {
            if pair[i] {
                first[i] = first[i].min(i - 1);
            }
            if pair[first[i]] && first[i] < i {
                first[i] -= 1;
            }
        }
        let mut start = Vec::with_capacity(n + 1);
        let mut len = 0;
        for (i, &f) in first.iter().enumerate() {
            start.push(len);
            len += i - f + 1;
        }
        start.push(len);
        Envelope {
            first,
            start,
            len,
            pair,
        }
    }

    /// Order of the matrix.
    pub fn dim(&self) -> usize {
        self.first.len()
    }

    /// Width of row i below the diagonal, `i - fᵢ`.
    pub fn width(&self, i: usize) -> usize {
        i - self.first[i]
    }

    /// Number of stored entries (lower triangle inside the envelope, diagonal included).
    pub fn stored(&self) -> usize {
        self.len
    }

    /// Storage index of entry `(r, c)` (either order); `None` outside the envelope.
    pub fn slot(&self, r: usize, c: usize) -> Option<usize> {
        let (hi, lo) = if r >= c { (r, c) } else { (c, r) };
        (lo >= self.first[hi]).then(|| self.start[hi] + lo - self.first[hi])
    }

    /// `y = K x` for the values `k` stored in this envelope.
    pub fn multiply(&self, k: &[f64], x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..self.dim() {
            let f = self.first[i];
            let row = &k[self.start[i]..self.start[i + 1]];
            let (off, diag) = row.split_at(row.len() - 1);
            let mut acc = diag[0] * x[i];
            for (a, (&kij, &xj)) in off.iter().zip(&x[f..i]).enumerate() {
                acc += kij * xj;
                y[f + a] += kij * x[i];
            }
            y[i] += acc;
        }
    }
}

/// Inner product with four partial sums (vectorises; the order of summation is fixed).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0f64; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        for l in 0..4 {
            s[l] += a[4 * c + l] * b[4 * c + l];
        }
    }
    let mut tail = 0.0;
    for i in 4 * chunks..n {
        tail += a[i] * b[i];
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

/// The factors `L` (unit lower triangle, stored in the envelope) and the block diagonal `D`
/// (1 × 1 and 2 × 2 pivots) of a matrix.
#[derive(Clone, Debug)]
pub struct LdlFactors {
    envelope: Envelope,
    /// `L` below the diagonal and `D`'s diagonal on it, in the envelope's storage (`L` is the
    /// identity inside a 2 × 2 block: zero at the partner's column).
    values: Vec<f64>,
    /// `D`'s off-diagonal entry of the 2 × 2 block ending at row i.
    offdiag: Vec<f64>,
}

/// Turns `row`'s `W` entries in columns `fi..end` into `L = W D⁻¹`, block by block of `D`
/// (rows `done` already factorised); returns `Σₖ wₖ lₖ`, the row's update of its pivot.
fn to_l(
    env: &Envelope,
    done: &[f64],
    offdiag: &[f64],
    row: &mut [f64],
    fi: usize,
    end: usize,
) -> f64 {
    let mut sum = 0.0;
    let mut k = fi;
    while k < end {
        let dk = done[env.start[k + 1] - 1];
        if k + 1 < end && env.pair[k + 1] {
            let (a, b, c) = (dk, offdiag[k + 1], done[env.start[k + 2] - 1]);
            let (w1, w2) = (row[k - fi], row[k + 1 - fi]);
            let (l1, l2) = block_solve(w1, w2, a, b, c, a * c - b * b);
            sum += w1 * l1 + w2 * l2;
            row[k - fi] = l1;
            row[k + 1 - fi] = l2;
            k += 2;
        } else {
            let (w, l) = (row[k - fi], row[k - fi] / dk);
            sum += w * l;
            row[k - fi] = l;
            k += 1;
        }
    }
    sum
}

/// Counts the 1 × 1 pivot `d` of row i, or fails on a zero or non-finite one.
fn single_inertia(i: usize, d: f64, tolerance: f64, inertia: &mut Inertia) -> Result<(), LdlError> {
    if !d.is_finite() {
        return Err(LdlError::NonFinitePivot { index: i });
    }
    if d.abs() <= tolerance {
        return Err(LdlError::ZeroPivot { index: i, value: d });
    }
    if d > 0.0 {
        inertia.positive += 1;
    } else {
        inertia.negative += 1;
    }
    Ok(())
}

/// Counts the 2 × 2 pivot `[[a, b], [b, d]]` ending at row i: one eigenvalue of each sign when
/// its determinant is negative, else two of the sign of its trace.
fn block_inertia(
    i: usize,
    a: f64,
    b: f64,
    d: f64,
    tolerance: f64,
    inertia: &mut Inertia,
) -> Result<(), LdlError> {
    let det = a * d - b * b;
    let scale = a.abs().max(d.abs()).max(b.abs());
    if !det.is_finite() {
        return Err(LdlError::NonFinitePivot { index: i });
    }
    if det.abs() <= tolerance * scale.max(1.0) {
        return Err(LdlError::ZeroPivot {
            index: i,
            value: det,
        });
    }
    if det < 0.0 {
        inertia.positive += 1;
        inertia.negative += 1;
    } else if a + d > 0.0 {
        inertia.positive += 2;
    } else {
        inertia.negative += 2;
    }
    Ok(())
}

/// `(w₁, w₂) B⁻¹` for the symmetric 2 × 2 block `B = [[a, b], [b, c]]` of determinant `det`.
fn block_solve(w1: f64, w2: f64, a: f64, b: f64, c: f64, det: f64) -> (f64, f64) {
    ((w1 * c - w2 * b) / det, (w2 * a - w1 * b) / det)
}

impl LdlFactors {
    /// Storage for the factors of matrices with this envelope.
    pub fn new(envelope: Envelope) -> LdlFactors {
        let values = vec![0.0; envelope.stored()];
        let offdiag = vec![0.0; envelope.dim()];
        LdlFactors {
            envelope,
            values,
            offdiag,
        }
    }

    /// The envelope.
    pub fn envelope(&self) -> &Envelope {
        &self.envelope
    }

    /// Factorises the matrix whose stored values are `k` (same envelope). A pivot with
    /// `|dᵢ| ≤ pivot_tolerance` is an error.
    pub fn factorize(&mut self, k: &[f64], pivot_tolerance: f64) -> Result<Inertia, LdlError> {
        self.factorize_shifted(k, &[], pivot_tolerance)
    }

    /// Factorises `k` plus `shift` added to stored entry `slot` for every `(slot, shift)` (a
    /// regularisation, without a copy of `k`).
    pub fn factorize_shifted(
        &mut self,
        k: &[f64],
        shifts: &[(usize, f64)],
        pivot_tolerance: f64,
    ) -> Result<Inertia, LdlError> {
        self.values.copy_from_slice(k);
        self.factorize_stored(shifts, pivot_tolerance)
    }

    /// Factorises the values in `k` in place, taking its storage (`k` is left with the
    /// previous factors' storage): one pass over the envelope less than a copy.
    pub fn factorize_taking(
        &mut self,
        k: &mut Vec<f64>,
        shifts: &[(usize, f64)],
        pivot_tolerance: f64,
    ) -> Result<Inertia, LdlError> {
        std::mem::swap(&mut self.values, k);
        self.factorize_stored(shifts, pivot_tolerance)
    }

    fn factorize_stored(
        &mut self,
        shifts: &[(usize, f64)],
        pivot_tolerance: f64,
    ) -> Result<Inertia, LdlError> {
        let env = &self.envelope;
        for &(slot, shift) in shifts {
            self.values[slot] += shift;
        }
        let mut inertia = Inertia::default();
        let n = env.dim();
        for i in 0..n {
            let fi = env.first[i];
            let (done, rest) = self.values.split_at_mut(env.start[i]);
            let row = &mut rest[..i - fi + 1];
            // W = L D by rows: wᵢⱼ = kᵢⱼ - Σ_{k<j} wᵢₖ lⱼₖ (lⱼₖ is zero at j's block partner).
            for j in fi..i {
                let fj = env.first[j];
                let lo = fi.max(fj);
                let lj = &done[env.start[j] + lo - fj..env.start[j] + j - fj];
                let s = dot(&row[lo - fi..j - fi], lj);
                row[j - fi] -= s;
            }
            let second = env.pair[i];
            // L = W D⁻¹ over the earlier blocks (never this row's own), and Σ wᵢₖ lᵢₖ.
            let end = if second { i - 1 } else { i };
            let sum = to_l(env, done, &self.offdiag, row, fi, end);
            let d = row[i - fi] - sum;
            row[i - fi] = d;
            if i + 1 < n && env.pair[i + 1] {
                // The first row of a pair: its pivot is judged with the second.
                continue;
            }
            if second {
                // The block [[dᵢ₋₁, wᵢ,ᵢ₋₁], [wᵢ,ᵢ₋₁, dᵢ]] of this pair.
                let b = row[i - 1 - fi];
                row[i - 1 - fi] = 0.0;
                self.offdiag[i] = b;
                let a = done[env.start[i] - 1];
                block_inertia(i, a, b, d, pivot_tolerance, &mut inertia)?;
            } else {
                single_inertia(i, d, pivot_tolerance, &mut inertia)?;
            }
        }
        Ok(inertia)
    }

    /// Solves `L D Lᵀ x = b` in place (`b` becomes `x`).
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let env = &self.envelope;
        let n = env.dim();
        let diag = |i: usize| self.values[env.start[i + 1] - 1];
        for i in 0..n {
            let fi = env.first[i];
            let row = &self.values[env.start[i]..env.start[i + 1] - 1];
            b[i] -= dot(row, &b[fi..i]);
        }
        let mut i = 0;
        while i < n {
            if i + 1 < n && env.pair[i + 1] {
                let (a, o, c) = (diag(i), self.offdiag[i + 1], diag(i + 1));
                let (x1, x2) = block_solve(b[i], b[i + 1], a, o, c, a * c - o * o);
                b[i] = x1;
                b[i + 1] = x2;
                i += 2;
            } else {
                b[i] /= diag(i);
                i += 1;
            }
        }
        for i in (0..n).rev() {
            let fi = env.first[i];
            let row = &self.values[env.start[i]..env.start[i + 1] - 1];
            let xi = b[i];
            for (bk, &l) in b[fi..i].iter_mut().zip(row) {
                *bk -= l * xi;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible pseudo-random sequence in [-1, 1).
    fn noise(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// A KKT-shaped banded matrix with a dense last row and column: primal blocks with
    /// positive diagonal, constraint rows with a -δ diagonal.
    fn kkt_like(n: usize, seed: &mut u64) -> (Vec<(usize, usize)>, Vec<f64>) {
        let mut entries = Vec::new();
        let mut values = Vec::new();
        for i in 0..n {
            let dual = i % 3 == 2 && i + 1 < n;
            entries.push((i, i));
            values.push(if dual { -1e-3 } else { 2.0 + noise(seed).abs() });
            for j in i.saturating_sub(3)..i {
                entries.push((i, j));
                values.push(noise(seed));
            }
            if i + 1 < n {
                entries.push((n - 1, i));
                values.push(0.3 * noise(seed));
            }
        }
        (entries, values)
    }

    fn dense(n: usize, entries: &[(usize, usize)], values: &[f64]) -> Vec<Vec<f64>> {
        let mut a = vec![vec![0.0; n]; n];
        for (&(r, c), &v) in entries.iter().zip(values) {
            a[r][c] += v;
            if r != c {
                a[c][r] += v;
            }
        }
        a
    }

    #[test]
    fn solves_a_kkt_shaped_system_and_counts_the_inertia() {
        let mut seed = 7;
        let n = 40;
        let (entries, values) = kkt_like(n, &mut seed);
        let env = Envelope::new(n, &entries);
        let mut stored = vec![0.0; env.stored()];
        for (&(r, c), &v) in entries.iter().zip(&values) {
            stored[env.slot(r, c).unwrap()] += v;
        }
        let mut f = LdlFactors::new(env.clone());
        let inertia = f.factorize(&stored, 1e-300).unwrap();
        assert_eq!(inertia.positive + inertia.negative, n);
        let a = dense(n, &entries, &values);
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).cos()).collect();
        let b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a[i][j] * x[j]).sum())
            .collect();
        let mut y = vec![0.0; n];
        env.multiply(&stored, &x, &mut y);
        for i in 0..n {
            assert!((y[i] - b[i]).abs() < 1e-12, "multiply row {i}");
        }
        let mut sol = b.clone();
        f.solve_in_place(&mut sol);
        for i in 0..n {
            assert!(
                (sol[i] - x[i]).abs() < 1e-9,
                "x[{i}] = {} vs {}",
                sol[i],
                x[i]
            );
        }
        // Inertia by Sylvester: the same counts as the signs of the eigenvalues, checked
        // here through a second, independent ordering (the reversed one, dense).
        let mut rev = Vec::new();
        let mut rev_values = Vec::new();
        for (&(r, c), &v) in entries.iter().zip(&values) {
            rev.push((n - 1 - r, n - 1 - c));
            rev_values.push(v);
        }
        let renv = Envelope::new(n, &rev);
        let mut rstored = vec![0.0; renv.stored()];
        for (&(r, c), &v) in rev.iter().zip(&rev_values) {
            rstored[renv.slot(r, c).unwrap()] += v;
        }
        let mut rf = LdlFactors::new(renv);
        assert_eq!(rf.factorize(&rstored, 1e-300).unwrap(), inertia);
    }

    /// A chain of `[[0, 1], [1, 0]]` blocks (a multiplier paired with the state it
    /// constrains: a zero diagonal either way round) coupled to their neighbours: a 1 × 1
    /// factorisation meets a zero pivot at once, the 2 × 2 pivots solve it and count one
    /// positive and one negative eigenvalue per block.
    #[test]
    fn two_by_two_pivots_factorise_what_single_pivots_cannot() {
        let blocks = 12;
        let n = 2 * blocks + 1;
        let mut entries = Vec::new();
        let mut values = Vec::new();
        let mut pair = vec![false; n];
        for b in 0..blocks {
            let (r, s) = (2 * b, 2 * b + 1);
            pair[s] = true;
            entries.push((r, r));
            values.push(0.0);
            entries.push((s, s));
            values.push(if b % 3 == 0 { 0.5 } else { 0.0 });
            entries.push((s, r));
            values.push(1.0 + 0.1 * b as f64);
            if b > 0 {
                entries.push((r, r - 1));
                values.push(0.3);
            }
            entries.push((n - 1, s));
            values.push(0.2);
        }
        entries.push((n - 1, n - 1));
        values.push(3.0);
        let fill = |env: &Envelope| {
            let mut k = vec![0.0; env.stored()];
            for (&(r, c), &v) in entries.iter().zip(&values) {
                k[env.slot(r, c).unwrap()] += v;
            }
            k
        };
        let single = Envelope::new(n, &entries);
        assert!(LdlFactors::new(single.clone())
            .factorize(&fill(&single), 1e-300)
            .is_err());
        let env = Envelope::with_pairs(n, &entries, &pair);
        let k = fill(&env);
        let mut f = LdlFactors::new(env.clone());
        let inertia = f.factorize(&k, 1e-300).unwrap();
        assert_eq!(inertia.negative, blocks);
        assert_eq!(inertia.positive, blocks + 1);
        let x: Vec<f64> = (0..n).map(|i| (0.7 * i as f64).sin()).collect();
        let mut b = vec![0.0; n];
        env.multiply(&k, &x, &mut b);
        f.solve_in_place(&mut b);
        for i in 0..n {
            assert!((b[i] - x[i]).abs() < 1e-12, "x[{i}]: {} vs {}", b[i], x[i]);
        }
    }

    #[test]
    fn the_envelope_bounds_the_fill() {
        // Arrow matrix with the dense row last: envelope of row i is {i-1, i}, last row full.
        let n = 6;
        let mut e: Vec<(usize, usize)> = (1..n - 1).map(|i| (i, i - 1)).collect();
        e.extend((0..n - 1).map(|j| (n - 1, j)));
        let env = Envelope::new(n, &e);
        assert_eq!(env.stored(), 1 + 4 * 2 + n);
        assert_eq!(env.slot(0, 3), None);
        assert_eq!(env.slot(3, 2), env.slot(2, 3));
    }

    #[test]
    fn a_zero_pivot_is_an_error_with_its_row() {
        let env = Envelope::new(2, &[(1, 0)]);
        let mut f = LdlFactors::new(env.clone());
        // [[1, 1], [1, 1]] is singular: d₁ = 0.
        let mut k = vec![0.0; env.stored()];
        k[env.slot(0, 0).unwrap()] = 1.0;
        k[env.slot(1, 0).unwrap()] = 1.0;
        k[env.slot(1, 1).unwrap()] = 1.0;
        assert!(matches!(
            f.factorize(&k, 1e-14),
            Err(LdlError::ZeroPivot { index: 1, .. })
        ));
    }
}

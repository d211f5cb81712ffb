//! The AVX2 kernels of [`super::PackedCsr`]. Every slot index is below the
//! slot count (slice `c` ends at `slots[c + 1]`, and `narrow`/`wide` hold
//! one source per slot of their slices), every source is `< node_count ==
//! output.len() < 2^31`, and every weight code is `< 256 == table.len()`,
//! so no gather needs a mask and none reads out of bounds.

use super::{LANES, PackedCsr, WIDE, Weights};
use std::arch::x86_64::*;

/// Where the weights are: `f32`s, or codes and their table.
#[derive(Clone, Copy)]
struct Ws {
    full: *const f32,
    table: *const f32,
    codes: *const u8,
}

/// The weights of slots `k … k+7`.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn weights<const CODED: bool>(w: Ws, k: usize) -> __m256 {
    // SAFETY: `k + 8` slots exist (see the module comment).
    unsafe {
        if CODED {
            let codes = _mm256_cvtepu8_epi32(_mm_loadl_epi64(w.codes.add(k).cast()));
            _mm256_i32gather_ps::<4>(w.table, codes)
        } else {
            _mm256_loadu_ps(w.full.add(k))
        }
    }
}

/// The sources of the slice's step whose indices start at `p`.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn narrow_sources(base: __m256i, p: *const u16) -> __m256i {
    // SAFETY: eight `u16` follow `p` (see the module comment).
    unsafe { _mm256_add_epi32(base, _mm256_cvtepu16_epi32(_mm_loadu_si128(p.cast()))) }
}

/// The eight sums of slice `c`.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn slice_sum<const CODED: bool>(g: &PackedCsr, w: Ws, out: *const f32, c: usize) -> __m256 {
    let (mut k, hi) = (g.slots[c] as usize, g.slots[c + 1] as usize);
    let at = g.at[c] as usize;
    let mut sum = _mm256_setzero_ps();
    // SAFETY: see the module comment.
    unsafe {
        if g.bases[c] == WIDE {
            let mut p = g.wide.as_ptr().add(at);
            while k < hi {
                let x = _mm256_i32gather_ps::<4>(out, _mm256_loadu_si256(p.cast()));
                // eq. (9), w_ij · O_j rounded, then added: no FMA, as in
                // `Csr::pull`.
                sum = _mm256_add_ps(sum, _mm256_mul_ps(weights::<CODED>(w, k), x));
                p = p.add(LANES);
                k += LANES;
            }
        } else {
            let base = _mm256_set1_epi32(g.bases[c] as i32);
            let mut p = g.narrow.as_ptr().add(at);
            while k < hi {
                let x = _mm256_i32gather_ps::<4>(out, narrow_sources(base, p));
                sum = _mm256_add_ps(sum, _mm256_mul_ps(weights::<CODED>(w, k), x));
                p = p.add(LANES);
                k += LANES;
            }
        }
    }
    sum
}

#[target_feature(enable = "avx2")]
unsafe fn pull_with<const CODED: bool>(g: &PackedCsr, w: Ws, output: &[f32], next: &mut [f32]) {
    let out = output.as_ptr();
    let full = g.node_count / LANES;
    for c in 0..g.bases.len() {
        // SAFETY: see the module comment; slice `c < full` writes nodes
        // `8c … 8c+7 < node_count == next.len()`.
        unsafe {
            let sum = slice_sum::<CODED>(g, w, out, c);
            if c < full {
                _mm256_storeu_ps(next.as_mut_ptr().add(c * LANES), sum);
            } else {
                let mut tail = [0f32; LANES];
                _mm256_storeu_ps(tail.as_mut_ptr(), sum);
                let rest = &mut next[c * LANES..];
                let len = rest.len();
                rest.copy_from_slice(&tail[..len]);
            }
        }
    }
}

#[target_feature(enable = "avx2")]
pub(super) unsafe fn pull(g: &PackedCsr, output: &[f32], next: &mut [f32]) {
    let none = Ws {
        full: std::ptr::null(),
        table: std::ptr::null(),
        codes: std::ptr::null(),
    };
    // SAFETY: the caller checked AVX2; the pointers are the graph's own.
    unsafe {
        match &g.weights {
            Weights::Full(f) => pull_with::<false>(
                g,
                Ws {
                    full: f.as_ptr(),
                    ..none
                },
                output,
                next,
            ),
            Weights::Coded { table, codes } => pull_with::<true>(
                g,
                Ws {
                    table: table.as_ptr(),
                    codes: codes.as_ptr(),
                    ..none
                },
                output,
                next,
            ),
        }
    }
}

#[target_feature(enable = "avx2")]
pub(super) unsafe fn gather(g: &PackedCsr, output: &[f32]) -> u32 {
    let out = output.as_ptr().cast::<i32>();
    let mut acc = _mm256_setzero_si256();
    for c in 0..g.bases.len() {
        let (mut k, hi) = (g.slots[c] as usize, g.slots[c + 1] as usize);
        let at = g.at[c] as usize;
        // SAFETY: see the module comment.
        unsafe {
            if g.bases[c] == WIDE {
                let mut p = g.wide.as_ptr().add(at);
                while k < hi {
                    let x = _mm256_i32gather_epi32::<4>(out, _mm256_loadu_si256(p.cast()));
                    acc = _mm256_xor_si256(acc, x);
                    p = p.add(LANES);
                    k += LANES;
                }
            } else {
                let base = _mm256_set1_epi32(g.bases[c] as i32);
                let mut p = g.narrow.as_ptr().add(at);
                while k < hi {
                    let x = _mm256_i32gather_epi32::<4>(out, narrow_sources(base, p));
                    acc = _mm256_xor_si256(acc, x);
                    p = p.add(LANES);
                    k += LANES;
                }
            }
        }
    }
    let mut lanes = [0u32; LANES];
    // SAFETY: an 8-lane store into 8 u32.
    unsafe { _mm256_storeu_si256(lanes.as_mut_ptr().cast(), acc) };
    lanes.iter().fold(0, |a, &b| a ^ b)
}

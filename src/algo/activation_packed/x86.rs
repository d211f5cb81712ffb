//! The AVX2 kernels of [`super::PackedCsr`], one panel at a time. Every
//! slot index is below the slot count (slice `c` ends at `slots[c + 1]`,
//! and `narrow`/`wide` hold one source per slot of their slices, in slice
//! order), every source is `< node_count ==
//! output.len() < 2^31`, and every weight code is `< 256 == table.len()`,
//! so no gather needs a mask and none reads out of bounds.

use super::{LANES, Panel, WIDE, Weights};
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

/// A slice's two window bases, as [`narrow_sources`] uses them.
#[derive(Clone, Copy)]
struct Windows {
    first: __m256i,
    /// `second - first`.
    step: __m256i,
}

#[target_feature(enable = "avx2")]
#[inline]
fn windows(bases: [u32; 2]) -> Windows {
    Windows {
        first: _mm256_set1_epi32(bases[0] as i32),
        step: _mm256_set1_epi32(bases[1].wrapping_sub(bases[0]) as i32),
    }
}

/// The sources of the slice's step whose codes start at `p`: bit 15 of a
/// code picks the window, the rest is the offset in it.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn narrow_sources(w: Windows, p: *const u16) -> __m256i {
    // SAFETY: eight `u16` follow `p` (see the module comment).
    unsafe {
        let v = _mm256_cvtepu16_epi32(_mm_loadu_si128(p.cast()));
        let second = _mm256_srai_epi32(_mm256_slli_epi32::<16>(v), 31);
        let base = _mm256_add_epi32(w.first, _mm256_and_si256(second, w.step));
        _mm256_add_epi32(base, _mm256_and_si256(v, _mm256_set1_epi32(0x7fff)))
    }
}

/// Where the next slice's sources start: the kernels walk the slices in
/// order, so no per-slice offset is stored.
struct Cursor {
    narrow: *const u16,
    wide: *const u32,
}

impl Cursor {
    fn new(g: &Panel) -> Self {
        Self {
            narrow: g.narrow.as_ptr(),
            wide: g.wide.as_ptr(),
        }
    }
}

/// The eight sums of slice `c`, going on from `sum`.
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn slice_sum<const CODED: bool>(
    g: &Panel,
    w: Ws,
    out: *const f32,
    c: usize,
    at: &mut Cursor,
    mut sum: __m256,
) -> __m256 {
    let (mut k, hi) = (g.slots[c] as usize, g.slots[c + 1] as usize);
    // SAFETY: see the module comment.
    unsafe {
        if g.bases[c][0] == WIDE {
            let mut p = at.wide;
            while k < hi {
                let x = _mm256_i32gather_ps::<4>(out, _mm256_loadu_si256(p.cast()));
                // eq. (9), w_ij · O_j rounded, then added: no FMA, as in
                // `Csr::pull`.
                sum = _mm256_add_ps(sum, _mm256_mul_ps(weights::<CODED>(w, k), x));
                p = p.add(LANES);
                k += LANES;
            }
            at.wide = p;
        } else {
            let win = windows(g.bases[c]);
            let mut p = at.narrow;
            while k < hi {
                let x = _mm256_i32gather_ps::<4>(out, narrow_sources(win, p));
                sum = _mm256_add_ps(sum, _mm256_mul_ps(weights::<CODED>(w, k), x));
                p = p.add(LANES);
                k += LANES;
            }
            at.narrow = p;
        }
    }
    sum
}

#[target_feature(enable = "avx2")]
unsafe fn pull_with<const CODED: bool>(
    g: &Panel,
    w: Ws,
    output: &[f32],
    next: &mut [f32],
    (first, stream): (bool, bool),
) {
    let out = output.as_ptr();
    let full = next.len() / LANES;
    let mut cursor = Cursor::new(g);
    for c in 0..g.bases.len() {
        // SAFETY: see the module comment; slice `c < full` reads and
        // writes nodes `8c … 8c+7 < node_count == next.len()`.
        unsafe {
            let at = next.as_mut_ptr().add(c * LANES);
            if c < full {
                // A later panel goes on from the sums the earlier left.
                let init = if first {
                    _mm256_setzero_ps()
                } else {
                    _mm256_loadu_ps(at)
                };
                let sum = slice_sum::<CODED>(g, w, out, c, &mut cursor, init);
                if stream {
                    // Around the caches: no line of `next` is read for
                    // ownership first (`at` is 16-byte aligned, checked by
                    // the caller).
                    _mm_stream_ps(at, _mm256_castps256_ps128(sum));
                    _mm_stream_ps(at.add(4), _mm256_extractf128_ps::<1>(sum));
                } else {
                    _mm256_storeu_ps(at, sum);
                }
            } else {
                let rest = &mut next[c * LANES..];
                let mut tail = [0f32; LANES];
                if !first {
                    tail[..rest.len()].copy_from_slice(rest);
                }
                let init = _mm256_loadu_ps(tail.as_ptr());
                let sum = slice_sum::<CODED>(g, w, out, c, &mut cursor, init);
                _mm256_storeu_ps(tail.as_mut_ptr(), sum);
                let len = rest.len();
                rest.copy_from_slice(&tail[..len]);
            }
        }
    }
    if stream {
        _mm_sfence();
    }
}

/// `mode`: (the first panel, streaming stores).
#[target_feature(enable = "avx2")]
pub(super) unsafe fn pull(g: &Panel, output: &[f32], next: &mut [f32], mode: (bool, bool)) {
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
                mode,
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
                mode,
            ),
        }
    }
}

#[target_feature(enable = "avx2")]
pub(super) unsafe fn gather(g: &Panel, output: &[f32]) -> u32 {
    let out = output.as_ptr().cast::<i32>();
    let mut acc = _mm256_setzero_si256();
    let (mut narrow, mut wide) = (g.narrow.as_ptr(), g.wide.as_ptr());
    for c in 0..g.bases.len() {
        let (mut k, hi) = (g.slots[c] as usize, g.slots[c + 1] as usize);
        // SAFETY: see the module comment.
        unsafe {
            if g.bases[c][0] == WIDE {
                while k < hi {
                    let x = _mm256_i32gather_epi32::<4>(out, _mm256_loadu_si256(wide.cast()));
                    acc = _mm256_xor_si256(acc, x);
                    wide = wide.add(LANES);
                    k += LANES;
                }
            } else {
                let win = windows(g.bases[c]);
                while k < hi {
                    let x = _mm256_i32gather_epi32::<4>(out, narrow_sources(win, narrow));
                    acc = _mm256_xor_si256(acc, x);
                    narrow = narrow.add(LANES);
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

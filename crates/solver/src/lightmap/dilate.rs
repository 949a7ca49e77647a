//! Dilation: uncovered and invalid texels take the mean of their valid neighbours, ring by
//! ring, so bilinear filtering never reads an empty texel.

use crate::lightmap::page::PageResult;
use glam::Vec3;

/// Returns the page values with `rings` rings of dilation; invalid texels are refilled first.
pub fn dilated(p: &PageResult, rings: u32) -> Vec<Vec3> {
    dilated_values(p, &p.value, rings)
}

/// [`dilated`] of any per-texel values of the page (its directional planes), filled from the
/// same texels in the same order as its values.
pub fn dilated_values(p: &PageResult, values: &[Vec3], rings: u32) -> Vec<Vec3> {
    let (w, h) = (p.width as i64, p.height as i64);
    let mut val = values.to_vec();
    let mut ok: Vec<bool> = p.covered.iter().zip(&p.invalid).map(|(c, i)| *c && !*i).collect();
    // Invalid texels must be filled whatever the ring count: iterate until none is left
    // (bounded by the page size), then grow `rings` more.
    let mut pending_invalid = p.invalid.iter().filter(|x| **x).count();
    let mut ring = 0;
    while ring < rings || pending_invalid > 0 {
        let mut next_val = val.clone();
        let mut next_ok = ok.clone();
        let mut changed = false;
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                if ok[i] {
                    continue;
                }
                let (mut sum, mut n) = (Vec3::ZERO, 0);
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (xx, yy) = (x + dx, y + dy);
                        if xx < 0 || yy < 0 || xx >= w || yy >= h {
                            continue;
                        }
                        let j = (yy * w + xx) as usize;
                        if ok[j] {
                            sum += val[j];
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    next_val[i] = sum / n as f32;
                    next_ok[i] = true;
                    changed = true;
                    if p.invalid[i] {
                        pending_invalid -= 1;
                    }
                }
            }
        }
        val = next_val;
        ok = next_ok;
        ring += 1;
        if !changed {
            break;
        }
    }
    val
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_padding_and_invalid_texels_from_neighbours() {
        let (w, h) = (5u32, 1u32);
        let p = PageResult {
            width: w,
            height: h,
            value: vec![Vec3::ZERO, Vec3::ONE, Vec3::splat(9.0), Vec3::splat(3.0), Vec3::ZERO],
            variance: vec![0.0; 5],
            covered: vec![false, true, true, true, false],
            invalid: vec![false, false, true, false, false],
            samples: vec![0; 5],
            detail: vec![0.0; 5],
            half_difference: vec![Vec3::ZERO; 5],
            probe: None,
            directional: None,
            punctual: None,
        };
        let d = dilated(&p, 1);
        assert_eq!(d[0], Vec3::ONE);
        assert_eq!(d[2], Vec3::splat(2.0), "invalid texel replaced by its valid neighbours' mean");
        assert_eq!(d[4], Vec3::splat(3.0));
    }
}

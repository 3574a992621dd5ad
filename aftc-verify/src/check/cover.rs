//! Coverage: a certificate's maps and patches must cover the claimed box.

use crate::interval::round;
use crate::sos::{UnitDomain, UnitMap};

/// Whether `map` is a map from `domain` (the reference domain the certificate's bounds are
/// valid on) with positive finite scales onto a superset of the box `bx`, with the image's ends
/// rounded inward.
pub(super) fn map_covers(map: &UnitMap, domain: UnitDomain, bx: &[(f64, f64)]) -> bool {
    if map.domain != domain || map.offset.len() != bx.len() || map.scale.len() != bx.len() {
        return false;
    }
    bx.iter()
        .zip(map.offset.iter().zip(&map.scale))
        .all(|(&(lo, hi), (&c, &h))| {
            let image_lo = match map.domain {
                UnitDomain::ZeroOne => c,
                UnitDomain::Symmetric => round::sub(c, h).up(),
            };
            let image_hi = round::add(c, h).down();
            h > 0.0 && h.is_finite() && c.is_finite() && image_lo <= lo && hi <= image_hi
        })
}

/// Whether the closed boxes `patches` cover the box `target`: split `target` at faces of the
/// patches that cut through it until each part lies inside one patch.
pub(super) fn patches_cover(target: &[(f64, f64)], patches: &[&[(f64, f64)]]) -> bool {
    let hits: Vec<&[(f64, f64)]> = patches
        .iter()
        .copied()
        .filter(|p| overlaps(p, target))
        .collect();
    if hits.iter().any(|p| contains(p, target)) {
        return true;
    }
    // An overlapping patch that does not contain the target has a face strictly inside it.
    let cut = hits.iter().find_map(|p| {
        (0..target.len()).find_map(|i| {
            let (lo, hi) = target[i];
            [p[i].0, p[i].1]
                .into_iter()
                .find(|&c| lo < c && c < hi)
                .map(|c| (i, c))
        })
    });
    let Some((i, c)) = cut else { return false };
    let (mut a, mut b) = (target.to_vec(), target.to_vec());
    a[i].1 = c;
    b[i].0 = c;
    patches_cover(&a, &hits) && patches_cover(&b, &hits)
}

/// Whether `p` meets `t` in a set of `t`'s dimension.
fn overlaps(p: &[(f64, f64)], t: &[(f64, f64)]) -> bool {
    p.iter().zip(t).all(|(&(pl, ph), &(tl, th))| {
        if tl < th {
            pl < th && ph > tl
        } else {
            pl <= tl && tl <= ph
        }
    })
}

fn contains(p: &[(f64, f64)], t: &[(f64, f64)]) -> bool {
    p.iter()
        .zip(t)
        .all(|(&(pl, ph), &(tl, th))| pl <= tl && th <= ph)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bisection_patches_cover_and_a_gap_is_found() {
        let a: &[(f64, f64)] = &[(0.0, 0.5), (0.0, 1.0)];
        let b: &[(f64, f64)] = &[(0.5, 1.0), (0.0, 0.5)];
        let c: &[(f64, f64)] = &[(0.5, 1.0), (0.5, 1.0)];
        let target = [(0.0, 1.0), (0.0, 1.0)];
        assert!(patches_cover(&target, &[a, b, c]));
        assert!(!patches_cover(&target, &[a, b]));
        let shrunk: &[(f64, f64)] = &[(0.5, 1.0), (0.5, 0.999)];
        assert!(!patches_cover(&target, &[a, b, shrunk]));
        assert!(patches_cover(&[(0.25, 0.25), (0.0, 1.0)], &[a]));
    }

    #[test]
    fn maps_cover_only_their_image() {
        let bx = [(-1.0, 3.0)];
        assert!(map_covers(
            &UnitMap::zero_one(&bx),
            UnitDomain::ZeroOne,
            &bx
        ));
        assert!(map_covers(
            &UnitMap::symmetric(&bx),
            UnitDomain::Symmetric,
            &bx
        ));
        assert!(!map_covers(
            &UnitMap::symmetric(&bx),
            UnitDomain::ZeroOne,
            &bx
        ));
        let short = UnitMap {
            offset: vec![1.0],
            scale: vec![1.999],
            domain: UnitDomain::Symmetric,
        };
        assert!(!map_covers(&short, UnitDomain::Symmetric, &bx));
        let flipped = UnitMap {
            offset: vec![3.0],
            scale: vec![-4.0],
            domain: UnitDomain::ZeroOne,
        };
        assert!(!map_covers(&flipped, UnitDomain::ZeroOne, &bx));
    }
}

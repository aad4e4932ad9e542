//! Polyline simplification: Ramer–Douglas–Peucker after a light smoothing of the pixel path.
//!
//! References: U. Ramer, *An iterative procedure for the polygonal approximation of plane curves*,
//! CGIP 1(3), 1972, doi:10.1016/S0146-664X(72)80017-0; D. Douglas, T. Peucker, *Algorithms for the
//! reduction of the number of points required to represent a digitized line or its caricature*,
//! Cartographica 10(2), 1973, doi:10.3138/FM57-6770-U75U-7727.

use crate::pipeline::definitions::Point;

/// The path's points averaged over a window of `2·half + 1` (ends kept as they are), so that the
/// half-pixel staircase of a digital line does not read as curvature.
pub fn smooth(points: &[Point], half: usize) -> Vec<Point> {
    let n = points.len();
    (0..n)
        .map(|i| {
            let k = half.min(i).min(n - 1 - i);
            let window = &points[i - k..=i + k];
            let m = window.len() as f64;
            Point::new(window.iter().map(|p| p.x).sum::<f64>() / m, window.iter().map(|p| p.y).sum::<f64>() / m)
        })
        .collect()
}

/// A traced pixel path as the branch polyline the evidence judges and the analysis reports:
/// smoothed over 5 pixels, then simplified to within 1 px.
pub fn polyline(pixels: &[[u32; 2]]) -> Vec<Point> {
    let points: Vec<Point> = pixels.iter().map(|p| Point::new(f64::from(p[0]), f64::from(p[1]))).collect();
    simplify(&smooth(&points, 2), 1.0)
}

/// The fewest of `points` (first and last kept) such that every dropped point lies within
/// `tolerance_px` of the simplified line.
pub fn simplify(points: &[Point], tolerance_px: f64) -> Vec<Point> {
    if points.len() <= 2 {
        return points.to_vec();
    }
    let mut keep = vec![false; points.len()];
    keep[0] = true;
    keep[points.len() - 1] = true;
    let mut stack = vec![(0usize, points.len() - 1)];
    while let Some((a, b)) = stack.pop() {
        let (mut far, mut far_d) = (a, 0.0);
        for (i, p) in points.iter().enumerate().take(b).skip(a + 1) {
            let d = p.distance_to_segment(points[a], points[b]);
            if d > far_d {
                (far, far_d) = (i, d);
            }
        }
        if far_d > tolerance_px {
            keep[far] = true;
            stack.push((a, far));
            stack.push((far, b));
        }
    }
    points.iter().zip(keep).filter_map(|(&p, k)| k.then_some(p)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_staircase_is_two_points_and_an_arc_a_few() {
        let stairs: Vec<Point> = (0..50).map(|i| Point::new(f64::from(i), f64::from(i / 2))).collect();
        assert_eq!(simplify(&smooth(&stairs, 2), 1.0).len(), 2);
        let arc: Vec<Point> = (0..=90)
            .map(|d| {
                let t = f64::from(d).to_radians();
                Point::new(100.0 * t.cos(), 100.0 * t.sin())
            })
            .collect();
        let s = simplify(&arc, 1.0);
        assert!((4..=12).contains(&s.len()), "{}", s.len());
        assert!(arc.iter().all(|p| s.windows(2).any(|w| p.distance_to_segment(w[0], w[1]) <= 1.0)));
    }
}

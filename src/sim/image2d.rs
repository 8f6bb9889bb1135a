//! Plane geometry in the image: convex hulls and the closest points of two hulls.

use nalgebra::Vector2;

/// Indices of the convex hull of `pts`, counter-clockwise (Andrew's monotone chain).
pub fn convex_hull(pts: &[Vector2<f64>]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..pts.len()).collect();
    idx.sort_by(|&a, &b| pts[a].x.total_cmp(&pts[b].x).then(pts[a].y.total_cmp(&pts[b].y)));
    idx.dedup_by(|a, b| (pts[*a] - pts[*b]).norm() < 1e-15);
    if idx.len() < 3 {
        return idx;
    }
    let cross = |o: usize, a: usize, b: usize| {
        let (oa, ob) = (pts[a] - pts[o], pts[b] - pts[o]);
        oa.x * ob.y - oa.y * ob.x
    };
    let mut hull: Vec<usize> = vec![];
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &usize>> =
            if pass == 0 { Box::new(idx.iter()) } else { Box::new(idx.iter().rev()) };
        for &p in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// A closest pair: each side as a convex combination of its points `(index, weight)`.
#[derive(Clone, Debug)]
pub struct Closest {
    pub a: Vec<(usize, f64)>,
    pub b: Vec<(usize, f64)>,
}

fn edges(hull: &[usize]) -> Vec<(usize, usize)> {
    match hull.len() {
        0 => vec![],
        1 => vec![(hull[0], hull[0])],
        n => (0..n).map(|i| (hull[i], hull[(i + 1) % n])).collect(),
    }
}

/// Is `p` inside the convex hull (counter-clockwise) — on or in?
fn inside(p: &Vector2<f64>, pts: &[Vector2<f64>], hull: &[usize]) -> bool {
    if hull.len() < 3 {
        return false;
    }
    edges(hull).iter().all(|&(i, j)| {
        let (e, d) = (pts[j] - pts[i], p - pts[i]);
        e.x * d.y - e.y * d.x >= 0.0
    })
}

fn seg_intersect(p1: &Vector2<f64>, p2: &Vector2<f64>, q1: &Vector2<f64>, q2: &Vector2<f64>) -> bool {
    let cr = |a: Vector2<f64>, b: Vector2<f64>| a.x * b.y - a.y * b.x;
    let (r, s) = (p2 - p1, q2 - q1);
    let den = cr(r, s);
    if den.abs() < 1e-18 {
        return false;
    }
    let t = cr(q1 - p1, s) / den;
    let u = cr(q1 - p1, r) / den;
    (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)
}

/// The closest points of two convex hulls, or `None` when they overlap.
pub fn closest_between(pa: &[Vector2<f64>], ha: &[usize], pb: &[Vector2<f64>], hb: &[usize]) -> Option<Closest> {
    if ha.is_empty() || hb.is_empty() {
        return None;
    }
    if ha.iter().any(|&i| inside(&pa[i], pb, hb)) || hb.iter().any(|&i| inside(&pb[i], pa, ha)) {
        return None;
    }
    let (ea, eb) = (edges(ha), edges(hb));
    for &(i, j) in &ea {
        for &(k, l) in &eb {
            if i != j && k != l && seg_intersect(&pa[i], &pa[j], &pb[k], &pb[l]) {
                return None;
            }
        }
    }
    let mut best: Option<(f64, Closest)> = None;
    let mut consider = |d: f64, c: Closest| {
        if best.as_ref().is_none_or(|(bd, _)| d < *bd) {
            best = Some((d, c));
        }
    };
    // vertex of one hull against each edge of the other
    for &v in ha {
        for &(k, l) in &eb {
            let (t, d) = point_segment(&pa[v], &pb[k], &pb[l]);
            consider(d, Closest { a: vec![(v, 1.0)], b: vec![(k, 1.0 - t), (l, t)] });
        }
    }
    for &v in hb {
        for &(i, j) in &ea {
            let (t, d) = point_segment(&pb[v], &pa[i], &pa[j]);
            consider(d, Closest { a: vec![(i, 1.0 - t), (j, t)], b: vec![(v, 1.0)] });
        }
    }
    best.map(|(_, c)| c)
}

/// Parameter of the closest point of segment `[a, b]` to `p`, and the distance.
fn point_segment(p: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> (f64, f64) {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let t = if l2 <= 0.0 { 0.0 } else { ((p - a).dot(&ab) / l2).clamp(0.0, 1.0) };
    (t, (a + ab * t - p).norm())
}

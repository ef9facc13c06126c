//! The Pareto front of (time, error) points (S19): the settings no other setting beats on both
//! at once. Both coordinates are minimised.

/// For each point, whether it is on the Pareto front: no other point is at most as slow and at
/// most as wrong while strictly better in one of the two. Points with the same coordinates are
/// all on the front or all off it. Points with a NaN or infinite coordinate are never on it and
/// never push another point off it (an unmeasured point proves nothing).
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    points
        .iter()
        .map(|p| {
            finite(p)
                && !points.iter().filter(|q| finite(q)).any(|q| q.0 <= p.0 && q.1 <= p.1 && (q.0 < p.0 || q.1 < p.1))
        })
        .collect()
}

/// The indices of the front's points, ordered by time (then error): the line the plot draws.
pub fn front_order(points: &[(f64, f64)], on_front: &[bool]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..points.len()).filter(|&i| on_front.get(i).copied().unwrap_or(false)).collect();
    order.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0).then(points[a].1.total_cmp(&points[b].1)));
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    // Known points, known front. If this fails, the CSV, table and plot would mark dominated
    // settings as worth choosing (or hide good ones).
    #[test]
    fn known_front() {
        let points = [
            (1.0, 0.50),          // 0: fastest: front
            (2.0, 0.30),          // 1: front
            (2.5, 0.35),          // 2: dominated by 1
            (3.0, 0.10),          // 3: front
            (3.0, 0.20),          // 4: dominated by 3 (same time, more error)
            (4.0, 0.10),          // 5: dominated by 3 (same error, slower)
            (5.0, 0.05),          // 6: most accurate: front
            (2.0, 0.30),          // 7: equal to 1: front too
            (f64::NAN, 0.0),      // 8: unmeasured: never on the front
            (0.5, f64::INFINITY), // 9: unmeasured error: never on the front
        ];
        let front = pareto_front(&points);
        assert_eq!(front, vec![true, true, false, true, false, false, true, true, false, false]);
        assert_eq!(front_order(&points, &front), vec![0, 1, 7, 3, 6]);
    }

    // Edge cases: no points, one point (always optimal), and a point that is only better in one
    // coordinate does not dominate.
    #[test]
    fn small_inputs() {
        assert!(pareto_front(&[]).is_empty());
        assert_eq!(pareto_front(&[(1.0, 1.0)]), vec![true]);
        assert_eq!(pareto_front(&[(1.0, 2.0), (2.0, 1.0)]), vec![true, true]);
    }
}

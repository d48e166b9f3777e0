//! What a results file derives from its records: canonical order (by unit, so a resumed or
//! merged file lists its records exactly as an uninterrupted run does) and the scaling fits.

use super::plan::Plan;
use super::schema::{RunFile, ScalingFit};

/// Sort every list by unit (stably: a unit's own order is its run order) and refit the scaling
/// series.
pub fn normalise(file: &mut RunFile, plan: &Plan) {
    file.done_units.sort_unstable();
    file.done_units.dedup();
    file.records.sort_by_key(|r| r.unit);
    file.embree_records.sort_by_key(|r| r.unit);
    file.heatmaps.sort_by_key(|r| r.unit);
    file.images.sort_by_key(|r| r.unit);
    file.scaling = scaling_fits(file, plan);
}

/// Least-squares fit of `log y = log c + e · log x`: (exponent, coefficient, r²). `None` with
/// fewer than two distinct positive points.
pub fn power_fit(points: &[(usize, f64)]) -> Option<(f64, f64, f64)> {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0 && *y > 0.0 && y.is_finite())
        .map(|&(x, y)| ((x as f64).ln(), y.ln()))
        .collect();
    if p.len() < 2 {
        return None;
    }
    let n = p.len() as f64;
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxx: f64 = p.iter().map(|q| (q.0 - mx).powi(2)).sum();
    if sxx == 0.0 {
        return None;
    }
    let sxy: f64 = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum();
    let e = sxy / sxx;
    let a = my - e * mx;
    let ss_tot: f64 = p.iter().map(|q| (q.1 - my).powi(2)).sum();
    let ss_res: f64 = p.iter().map(|q| (q.1 - a - e * q.0).powi(2)).sum();
    let r2 = if ss_tot > 0.0 {
        1.0 - ss_res / ss_tot
    } else {
        1.0
    };
    Some((e, a.exp(), r2))
}

/// Per scaling series, member and figure: the points (triangles, value) and their power law.
/// Figures: `build_seconds`, `bytes`, and `trace_seconds:<kind>` at the plan's first count.
fn scaling_fits(file: &RunFile, plan: &Plan) -> Vec<ScalingFit> {
    let series_of = |unit: usize| {
        file.matrix
            .get(unit)
            .and_then(|u| plan.scenes.get(u.scene_index))
            .and_then(|s| s.series.clone())
    };
    let count = plan.counts.first().copied().unwrap_or(0);
    // (series, member, metric) → points, in first-seen order.
    type Key = (String, String, String);
    let mut groups: Vec<(Key, Vec<(usize, f64)>)> = Vec::new();
    let mut add = |key: (String, String, String), x: usize, y: f64| match groups
        .iter_mut()
        .find(|(k, _)| *k == key)
    {
        Some((_, v)) => {
            if !v.iter().any(|p| p.0 == x) {
                v.push((x, y))
            }
        }
        None => groups.push((key, vec![(x, y)])),
    };
    for r in &file.records {
        let Some(series) = series_of(r.unit) else {
            continue;
        };
        let (Some(b), Some(t)) = (&r.build, &r.trace) else {
            continue;
        };
        let x = r.scene.triangles;
        let m = r.accel.spec.clone();
        add(
            (series.clone(), m.clone(), "build_seconds".into()),
            x,
            b.seconds,
        );
        add(
            (series.clone(), m.clone(), "bytes".into()),
            x,
            b.stats.bytes as f64,
        );
        if r.rays.count == count {
            let key = (series, m, format!("trace_seconds:{}", r.rays.kind));
            add(key, x, t.median_seconds);
        }
    }
    for e in &file.embree_records {
        let Some(series) = series_of(e.unit) else {
            continue;
        };
        let x = e.triangles;
        let m = e.mode.clone();
        add(
            (series.clone(), m.clone(), "build_seconds".into()),
            x,
            e.build.seconds,
        );
        add(
            (series.clone(), m.clone(), "bytes".into()),
            x,
            e.build.stats.bytes as f64,
        );
        if e.count == count {
            let key = (series, m, format!("trace_seconds:{}", e.rays));
            add(key, x, e.median_seconds);
        }
    }
    groups
        .into_iter()
        .filter_map(|((series, member, metric), mut points)| {
            points.sort_by_key(|p| p.0);
            let (exponent, coefficient, r2) = power_fit(&points)?;
            Some(ScalingFit {
                series,
                member,
                metric,
                exponent,
                coefficient,
                r2,
                points,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_fit_recovers_exponents() {
        let pts: Vec<(usize, f64)> = [1024usize, 4096, 16384, 65536]
            .iter()
            .map(|&n| (n, 3e-7 * (n as f64).powf(1.25)))
            .collect();
        let (e, c, r2) = power_fit(&pts).unwrap();
        assert!((e - 1.25).abs() < 1e-9, "{e}");
        assert!((c / 3e-7 - 1.0).abs() < 1e-6, "{c}");
        assert!((r2 - 1.0).abs() < 1e-12);
        // n log n is fitted by an exponent a little above 1.
        let nlogn: Vec<(usize, f64)> = [1024usize, 4096, 16384, 65536, 262144]
            .iter()
            .map(|&n| (n, n as f64 * (n as f64).ln()))
            .collect();
        let (e, _, r2) = power_fit(&nlogn).unwrap();
        assert!(e > 1.05 && e < 1.15, "{e}");
        assert!(r2 > 0.99);
        assert!(power_fit(&[(10, 1.0)]).is_none());
        assert!(power_fit(&[(10, 1.0), (10, 2.0)]).is_none());
        assert!(power_fit(&[(10, 0.0), (100, 2.0)]).is_none());
    }
}

//! SVG line plots (plotters' SVG backend: no system fonts or libraries needed).

use plotters::prelude::*;

/// One curve: label and points (x, y).
pub struct Series<'a> {
    pub label: &'a str,
    pub points: Vec<(f64, f64)>,
}

/// The largest magnitude an axis shows: beyond it the padded span, and the tick spacing
/// computed from it, would overflow (a plotting library then loops on infinite ticks).
const AXIS_LIMIT: f64 = 1e300;

/// The axis range of `values`, padded by 5 %: finite values only, clamped to ±[`AXIS_LIMIT`],
/// and [0, 1] when none is finite. Points outside it are clipped when drawn.
pub fn span(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        let v = v.clamp(-AXIS_LIMIT, AXIS_LIMIT);
        (lo, hi) = (lo.min(v), hi.max(v));
    }
    if lo > hi {
        return 0.0..1.0;
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { lo.abs().max(1.0) * 0.05 };
    lo - pad..hi + pad
}

/// A line plot of `series` with axis labels, as SVG text.
pub fn lines(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> anyhow::Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        root.fill(&WHITE)?;
        let (x, y) = (
            span(series.iter().flat_map(|s| s.points.iter().map(|p| p.0))),
            span(series.iter().flat_map(|s| s.points.iter().map(|p| p.1))),
        );
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(x, y)?;
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw()?;
        for (k, s) in series.iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), colour.stroke_width(2)))?
                .label(s.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        root.present()?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values near f64::MAX, infinities and NaN give a finite, drawable axis (they made the
    /// tick computation loop for ever).
    #[test]
    fn extreme_values_give_a_finite_axis() {
        for values in [vec![0.0, 1.79e308], vec![-f64::MAX, f64::MAX], vec![f64::NAN, f64::INFINITY], vec![5.0, 5.0]] {
            let r = span(values.iter().copied());
            assert!(r.start.is_finite() && r.end.is_finite() && r.end > r.start, "{values:?}: {r:?}");
            assert!((r.end - r.start).is_finite());
        }
        let points = vec![(0.0, 0.0), (1.0, 1.79e308), (2.0, f64::NAN)];
        let svg = lines("extreme", "x (1)", "y (1)", &[Series { label: "a", points }]).unwrap();
        assert!(svg.starts_with("<svg"));
    }
}

//! PNG figures with plotters: grouped bar charts like the paper's Fig. 5–6 and time series
//! like Fig. 7–8. Text is drawn with the embedded DejaVu Sans (assets/fonts).

use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        // The font is embedded and valid; an error here would only lose text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(120, 120, 120),
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
];

fn err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> String + '_ {
    move |e| format!("{}: cannot draw figure: {e}", path.display())
}

/// A grouped bar chart: one group per scenario, one bar per series; `values[g][s]`.
pub fn bar_chart(
    path: &Path,
    title: &str,
    groups: &[&str],
    series: &[&str],
    values: &[Vec<f64>],
    y_label: &str,
) -> Result<(), String> {
    register_font();
    let e = err(path);
    let root = BitMapBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let ymax = values
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max)
        .max(1e-3)
        * 1.15;
    let ns = series.len() as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..groups.len() as f64, 0.0..ymax)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(groups.len() * 2 + 1)
        .x_label_formatter(&|x| {
            let i = x.floor() as usize;
            if (x - i as f64 - 0.5).abs() < 0.01 && i < groups.len() {
                groups[i].to_string()
            } else {
                String::new()
            }
        })
        .y_desc(y_label)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(&e)?;
    for (si, name) in series.iter().enumerate() {
        let color = PALETTE[si % PALETTE.len()];
        let bars = values.iter().enumerate().filter_map(move |(g, row)| {
            let v = *row.get(si)?;
            if !v.is_finite() {
                return None;
            }
            let x0 = g as f64 + 0.1 + 0.8 * si as f64 / ns;
            let x1 = x0 + 0.8 / ns * 0.9;
            Some(Rectangle::new([(x0, 0.0), (x1, v)], color.filled()))
        });
        chart
            .draw_series(bars)
            .map_err(&e)?
            .label(*name)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], color.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// Time series on one axis: `series[k] = (name, points)`.
pub fn time_series(
    path: &Path,
    title: &str,
    series: &[(&str, Vec<(f64, f64)>)],
    y_label: &str,
    y_range: Option<(f64, f64)>,
) -> Result<(), String> {
    register_font();
    let e = err(path);
    let root = BitMapBackend::new(path, (900, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let pts = series.iter().flat_map(|s| s.1.iter());
    let (mut t0, mut t1, mut lo, mut hi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(t, v) in pts {
        if t.is_finite() && v.is_finite() {
            t0 = t0.min(t);
            t1 = t1.max(t);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !t0.is_finite() {
        (t0, t1, lo, hi) = (0.0, 1.0, -1.0, 1.0);
    }
    if let Some(r) = y_range {
        (lo, hi) = r;
    }
    let pad = ((hi - lo) * 0.08).max(1e-6);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1.max(t0 + 1e-6), (lo - pad)..(hi + pad))
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_label)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(&e)?;
    for (k, (name, points)) in series.iter().enumerate() {
        let color = PALETTE[(k + 1) % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                points.iter().copied(),
                color.stroke_width(2),
            ))
            .map_err(&e)?
            .label(*name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

//! Histograms of GT quality: counts and a small SVG chart.

/// `bins` equal bins over [0, 1]: (from, to, count).
pub fn histogram(values: &[f64], bins: usize) -> Vec<(f64, f64, usize)> {
    let mut counts = vec![0usize; bins];
    for &v in values {
        if v.is_finite() {
            let k = ((v * bins as f64) as usize).min(bins - 1);
            counts[k] += 1;
        }
    }
    counts
        .iter()
        .enumerate()
        .map(|(k, &c)| (k as f64 / bins as f64, (k + 1) as f64 / bins as f64, c))
        .collect()
}

/// A bar chart of `bins` as a standalone SVG document.
pub fn histogram_svg(bins: &[(f64, f64, usize)], title: &str) -> String {
    let (w, h, left, bottom, top) = (640.0, 360.0, 60.0, 40.0, 40.0);
    let max = bins.iter().map(|b| b.2).max().unwrap_or(1).max(1) as f64;
    let bar_w = (w - left - 20.0) / bins.len().max(1) as f64;
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{title}</text>\n",
        w / 2.0
    );
    for (k, (from, _, count)) in bins.iter().enumerate() {
        let bh = (h - bottom - top) * *count as f64 / max;
        let x = left + k as f64 * bar_w;
        svg.push_str(&format!(
            "<rect x=\"{x:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{bh:.1}\" fill=\"#3b78c2\"><title>{from:.2}: {count}</title></rect>\n",
            h - bottom - bh,
            bar_w - 1.0
        ));
        if k % 4 == 0 {
            svg.push_str(&format!(
                "<text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{from:.1}</text>\n",
                h - bottom + 16.0
            ));
        }
    }
    svg.push_str(&format!(
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">1.0</text>\n<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">GT quality (mean of both views)</text>\n\
         <text x=\"16\" y=\"{}\" transform=\"rotate(-90 16 {})\" text-anchor=\"middle\">reconstructions (max {max})</text>\n</svg>\n",
        left + bins.len() as f64 * bar_w,
        h - bottom + 16.0,
        w / 2.0,
        h - 6.0,
        h / 2.0,
        h / 2.0
    ));
    svg
}

/// Line chart of quality-ranking curves (x: top n %, y: mean GT quality) as SVG.
pub fn curves_svg(series: &[(String, &[f64], &str)], title: &str) -> String {
    let (w, h, left, right, top, bottom) = (720.0, 440.0, 60.0, 220.0, 40.0, 44.0);
    let finite = series
        .iter()
        .flat_map(|s| s.1.iter().copied())
        .filter(|v| v.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = if lo < hi { (lo - 0.02, hi + 0.02) } else { (0.0, 1.0) };
    let x = |i: usize| left + (w - left - right) * i as f64 / 99.0;
    let y = |v: f64| top + (h - top - bottom) * (1.0 - (v - lo) / (hi - lo));
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<text x=\"{}\" y=\"24\" text-anchor=\"middle\" font-size=\"15\">{title}</text>\n\
         <line x1=\"{left}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\n<line x1=\"{left}\" y1=\"{top}\" x2=\"{left}\" y2=\"{}\" stroke=\"black\"/>\n",
        (w - right + left) / 2.0,
        h - bottom,
        w - right,
        h - bottom,
        h - bottom
    );
    for k in 0..=4 {
        let v = lo + (hi - lo) * k as f64 / 4.0;
        svg.push_str(&format!(
            "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{v:.2}</text>\n",
            left - 6.0,
            y(v) + 4.0
        ));
        let pct = 1 + 99 * k / 4;
        svg.push_str(&format!(
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{pct}</text>\n",
            x(pct - 1),
            h - bottom + 16.0
        ));
    }
    svg.push_str(&format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">top n % of reconstructions by score</text>\n",
        (w - right + left) / 2.0,
        h - 8.0
    ));
    for (k, (name, curve, colour)) in series.iter().enumerate() {
        let pts: Vec<String> = curve
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .map(|(i, v)| format!("{:.1},{:.1}", x(i), y(*v)))
            .collect();
        svg.push_str(&format!(
            "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\" points=\"{}\"/>\n",
            pts.join(" ")
        ));
        let ly = top + 18.0 * k as f64 + 10.0;
        svg.push_str(&format!(
            "<line x1=\"{}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{colour}\" stroke-width=\"2\"/><text x=\"{}\" y=\"{}\">{name}</text>\n",
            w - right + 10.0,
            w - right + 30.0,
            w - right + 36.0,
            ly + 4.0
        ));
    }
    svg.push_str("</svg>\n");
    svg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_counts_every_value_once() {
        let bins = histogram(&[0.0, 0.05, 0.5, 0.99, 1.0, f64::NAN], 10);
        assert_eq!(bins.iter().map(|b| b.2).sum::<usize>(), 5);
        assert_eq!(bins[0].2, 2);
        assert_eq!(bins[9].2, 2);
        assert!(histogram_svg(&bins, "t").starts_with("<svg"));
    }
}

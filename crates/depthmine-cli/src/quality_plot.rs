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

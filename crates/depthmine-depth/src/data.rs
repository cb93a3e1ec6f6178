//! Relative-depth samples and their two on-disk formats: the YouTube3D layout (`index.csv` of
//! `image_path,annotation_path`, each annotation a 5×N float32 .npy of y_A, x_A, y_B, x_B in
//! [0, 1] and r = +1 when A is farther), as `depthmine mine` writes it; and the DIW CSV (an
//! image line, then `y_A,x_A,y_B,x_B,relation,width,height` with 1-indexed pixel coordinates
//! and relation `<` (A closer) or `>` (A farther)).

use std::path::{Path, PathBuf};

use depthmine_dataset::{IndexLineProblem, ParseError};

use crate::error::DepthError;

/// One ordered pair: coordinates in [0, 1] of the image ((pixel + 0.5) / size); `relation`
/// +1 when A is farther than B, −1 when closer, 0 when equal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointPair {
    /// Row of point A in [0, 1].
    pub y_a: f32,
    /// Column of point A in [0, 1].
    pub x_a: f32,
    /// Row of point B in [0, 1].
    pub y_b: f32,
    /// Column of point B in [0, 1].
    pub x_b: f32,
    /// +1 when A is farther than B, −1 when closer, 0 for equal depth.
    pub relation: i8,
}

/// An image and its pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The image file.
    pub image: PathBuf,
    /// Its labelled point pairs.
    pub pairs: Vec<PointPair>,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> DepthError + '_ {
    move |e| DepthError::Io {
        path: path.into(),
        source: e,
    }
}

fn resolve(base: &Path, p: &str) -> PathBuf {
    let p = Path::new(p.trim());
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

/// The pairs of a 5×N annotation's values (row-major: y_A, x_A, y_B, x_B, r), checked:
/// coordinates in [0, 1], r rounded to +1, −1 or 0 (equal), NaN refused. The message names the
/// pair; the caller adds the file.
pub fn annotation_pairs(data: &[f32], n: usize) -> Result<Vec<PointPair>, ParseError> {
    if n.checked_mul(5) != Some(data.len()) {
        return Err(ParseError::from(format!("{} values for 5×{n}", data.len())));
    }
    let mut pairs = Vec::with_capacity(n);
    for i in 0..n {
        let v: [f32; 5] = std::array::from_fn(|row| data[row * n + i]);
        if !v[..4].iter().all(|c| (0.0..=1.0).contains(c)) {
            return Err(ParseError::from(format!("pair {i} has coordinates outside [0, 1]")));
        }
        let relation = match v[4] {
            r if r > 0.5 => 1,
            r if r < -0.5 => -1,
            r if r.abs() <= 0.5 => 0,
            _ => return Err(ParseError::from(format!("pair {i} has relation NaN"))),
        };
        pairs.push(PointPair {
            y_a: v[0],
            x_a: v[1],
            y_b: v[2],
            x_b: v[3],
            relation,
        });
    }
    Ok(pairs)
}

/// Reads a YouTube3D index (paths relative to the index's folder) and every annotation. Every
/// path must stay inside that folder (relative, no `..`, no symbolic link out of it): an index
/// is data from elsewhere, not a licence to read any file.
pub fn read_youtube3d_index(index: &Path) -> Result<Vec<Sample>, DepthError> {
    let text = std::fs::read_to_string(index).map_err(io(index))?;
    let base = index.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for line in depthmine_dataset::index_lines(&text, base) {
        let line = line.map_err(|e| DepthError::Parse {
            path: index.into(),
            line: e.line,
            message: match e.problem {
                IndexLineProblem::Syntax => e.problem.to_string(),
                IndexLineProblem::Unsafe(u) => format!("{u} (paths must stay inside {})", base.display()),
            },
        })?;
        let (number, image, annotation) = (line.line, line.image, line.annotation);
        let parse = |message: String| DepthError::Parse {
            path: index.into(),
            line: number,
            message,
        };
        if !image.is_file() {
            return Err(parse(format!("image {} does not exist", image.display())));
        }
        let a = depthmine_dataset::read_npy_f32(&annotation).map_err(|e| parse(e.to_string()))?;
        let Some(n) = a.annotation_pairs() else {
            return Err(parse(format!(
                "{}: shape {:?} is not 5×N",
                annotation.display(),
                a.shape
            )));
        };
        let pairs = annotation_pairs(&a.data, n).map_err(|e| parse(format!("{}: {e}", annotation.display())))?;
        out.push(Sample { image, pairs });
    }
    Ok(out)
}

/// Reads a DIW CSV: for each image, its path line, then one pair line.
pub fn read_diw_csv(csv: &Path) -> Result<Vec<Sample>, DepthError> {
    let text = std::fs::read_to_string(csv).map_err(io(csv))?;
    parse_diw_csv(&text, csv)
}

/// [`read_diw_csv`] with relative image paths resolved against `image_root` instead of the
/// CSV's folder (DIW's release keeps its CSVs apart from its images).
pub fn read_diw_csv_with_images(csv: &Path, image_root: &Path) -> Result<Vec<Sample>, DepthError> {
    let text = std::fs::read_to_string(csv).map_err(io(csv))?;
    parse_diw_csv_in(&text, csv, image_root)
}

/// [`read_diw_csv`] on the file's text; `csv` names it in errors and image paths are
/// resolved against its folder.
pub fn parse_diw_csv(text: &str, csv: &Path) -> Result<Vec<Sample>, DepthError> {
    parse_diw_csv_in(text, csv, csv.parent().unwrap_or(Path::new(".")))
}

fn parse_diw_csv_in(text: &str, csv: &Path, base: &Path) -> Result<Vec<Sample>, DepthError> {
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty())
        .collect();
    if !lines.len().is_multiple_of(2) {
        return Err(DepthError::Parse {
            path: csv.into(),
            line: lines.last().map_or(0, |l| l.0),
            message: format!(
                "{} non-empty lines: image and annotation lines do not pair up",
                lines.len()
            ),
        });
    }
    let mut out = Vec::new();
    for chunk in lines.chunks(2) {
        let ((_, image), (line, annotation)) = (chunk[0], chunk[1]);
        let parse = |message: String| DepthError::Parse {
            path: csv.into(),
            line,
            message,
        };
        let f: Vec<&str> = annotation.split(',').map(str::trim).collect();
        if f.len() != 7 {
            return Err(parse(format!(
                "expected y_A,x_A,y_B,x_B,relation,width,height, got {annotation:?}"
            )));
        }
        let num = |i: usize| {
            f[i].parse::<f64>()
                .map_err(|_| parse(format!("field {} = {:?} is not a number", i + 1, f[i])))
        };
        let (ya, xa, yb, xb, w, h) = (num(0)?, num(1)?, num(2)?, num(3)?, num(5)?, num(6)?);
        if !(w >= 1.0 && h >= 1.0) {
            return Err(parse(format!("image size {w}×{h}")));
        }
        for (v, size, name) in [(ya, h, "y_A"), (xa, w, "x_A"), (yb, h, "y_B"), (xb, w, "x_B")] {
            if !(1.0..=size).contains(&v) {
                return Err(parse(format!(
                    "{name} = {v} outside 1..={size} (DIW coordinates are 1-indexed)"
                )));
            }
        }
        let relation = match f[4] {
            "<" => -1,
            ">" => 1,
            "=" => 0,
            other => return Err(parse(format!("relation {other:?} is not < or >"))),
        };
        // 1-indexed pixel p → centre of pixel p − 1 → (p − 1 + 0.5) / size.
        let n = |v: f64, s: f64| ((v - 0.5) / s) as f32;
        out.push(Sample {
            image: resolve(base, image),
            pairs: vec![PointPair {
                y_a: n(ya, h),
                x_a: n(xa, w),
                y_b: n(yb, h),
                x_b: n(xb, w),
                relation,
            }],
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("depthmine-depth-data-{name}-{}", std::process::id()));
        std::fs::remove_dir_all(&d).ok();
        std::fs::create_dir_all(&d).expect("tmp");
        d
    }

    #[test]
    fn diw_coordinates_are_one_indexed() {
        let d = tmp("diw");
        std::fs::write(d.join("a.png"), b"x").expect("write");
        std::fs::write(
            d.join("set.csv"),
            "a.png\n1,1,240,320,>,320,240\n./a.png\n10,20,30,40,<,320,240\n",
        )
        .expect("write");
        let s = read_diw_csv(&d.join("set.csv")).expect("reads");
        assert_eq!(s.len(), 2);
        let p = s[0].pairs[0];
        // Pixel (1, 1) is the top-left pixel: centre 0.5 / size; (240, 320) the bottom-right.
        assert_eq!((p.y_a, p.x_a), (0.5 / 240.0, 0.5 / 320.0));
        assert_eq!(((p.y_b * 240.0).floor(), (p.x_b * 320.0).floor()), (239.0, 319.0));
        assert_eq!((s[0].pairs[0].relation, s[1].pairs[0].relation), (1, -1));
        assert_eq!(s[0].image, d.join("a.png"));
        // Out of range, 0-indexed by mistake, bad relation, odd line count: named errors.
        for (bad, what) in [
            ("a.png\n0,1,2,2,>,320,240\n", "1-indexed"),
            ("a.png\n1,1,2,2,?,320,240\n", "relation"),
            ("a.png\n1,1,2,2,>,320,240\nb.png\n", "pair up"),
            ("a.png\n1,1,2,>,320,240\n", "expected"),
        ] {
            std::fs::write(d.join("bad.csv"), bad).expect("write");
            let e = read_diw_csv(&d.join("bad.csv")).expect_err(what).to_string();
            assert!(e.contains("bad.csv") && e.contains(what), "{e}");
        }
    }

    #[test]
    fn youtube3d_index_reads_npy_annotations() {
        let d = tmp("yt3d");
        std::fs::create_dir_all(d.join("images")).expect("mkdir");
        std::fs::write(d.join("images/0.jpg"), b"x").expect("write");
        let data = [
            0.1f32, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.0, 0.9, 1.0, 0.0, 1.0, 1.0, -1.0, 1.0,
        ];
        // 5 rows × 3 pairs.
        std::fs::write(d.join("a.npy"), depthmine_dataset::write_npy_f32(&[5, 3], &data)).expect("write");
        std::fs::write(d.join("index.csv"), "images/0.jpg,a.npy\n").expect("write");
        let s = read_youtube3d_index(&d.join("index.csv")).expect("reads");
        assert_eq!(s[0].pairs.len(), 3);
        assert_eq!(
            s[0].pairs[1],
            PointPair {
                y_a: 0.2,
                x_a: 0.5,
                y_b: 0.0,
                x_b: 0.0,
                relation: -1
            }
        );
        assert_eq!(
            s[0].pairs.iter().map(|p| p.relation).collect::<Vec<_>>(),
            vec![1, -1, 1]
        );
        // Count mismatch (an index line without its annotation), coordinates out of range.
        std::fs::write(d.join("index.csv"), "images/0.jpg,a.npy\nimages/0.jpg,missing.npy\n").expect("write");
        let e = read_youtube3d_index(&d.join("index.csv"))
            .expect_err("missing")
            .to_string();
        assert!(e.contains("index.csv:2") && e.contains("missing.npy"), "{e}");
        let mut out_of_range = data;
        out_of_range[0] = 1.5;
        std::fs::write(
            d.join("a.npy"),
            depthmine_dataset::write_npy_f32(&[5, 3], &out_of_range),
        )
        .expect("write");
        std::fs::write(d.join("index.csv"), "images/0.jpg,a.npy\n").expect("write");
        assert!(read_youtube3d_index(&d.join("index.csv"))
            .expect_err("range")
            .to_string()
            .contains("outside"));
    }

    /// Issue #12, finding 1: `depth train` followed absolute and `../` paths of any index.csv.
    #[test]
    fn index_paths_that_leave_the_folder_are_refused() {
        let root = std::env::temp_dir().join(format!("depthmine-index-escape-{}", std::process::id()));
        let d = root.join("ds");
        std::fs::create_dir_all(&d).expect("dir");
        image::RgbImage::new(4, 4).save(root.join("outside.png")).expect("png");
        std::fs::write(root.join("outside.npy"), depthmine_dataset::write_npy_f32(&[5, 0], &[])).expect("npy");
        for line in [
            "../outside.png,../outside.npy".to_string(),
            format!(
                "{},{}",
                root.join("outside.png").display(),
                root.join("outside.npy").display()
            ),
        ] {
            std::fs::write(d.join("index.csv"), format!("{line}\n")).expect("index");
            let e = read_youtube3d_index(&d.join("index.csv")).expect_err(&line).to_string();
            assert!(e.contains("index.csv:1") && e.contains("unsafe path"), "{e}");
        }
        std::fs::remove_dir_all(&root).ok();
    }
}

//! The depth model file: a magic line, one JSON header line (format version, the network's
//! configuration, the training size, every parameter's shape in visiting order, provenance),
//! then the parameters as little-endian f32. Written atomically.

use std::path::Path;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::error::DepthError;
use crate::model::{Hourglass, HourglassConfig, InputSize};

const MAGIC: &str = "depthmine-depth-model";
/// The model file format's version.
pub const VERSION: u32 = 1;
/// Largest training side a model file may declare (predict resizes every photo to it).
pub const MAX_SIDE: usize = 4096;

/// A network with what it needs to run.
#[derive(Debug, Clone)]
pub struct DepthModel {
    /// The network.
    pub net: Hourglass,
    /// Its configuration.
    pub config: HourglassConfig,
    /// Training size: images are resized to it.
    pub size: InputSize,
    /// Provenance: the training options and history.
    pub training: serde_json::Value,
}

#[derive(Serialize, Deserialize)]
struct Header {
    version: u32,
    config: HourglassConfig,
    height: usize,
    width: usize,
    shapes: Vec<Vec<usize>>,
    training: serde_json::Value,
}

struct Collect {
    shapes: Vec<Vec<usize>>,
    data: Vec<f32>,
    /// The first parameter whose values could not be read back (a visitor cannot return it).
    error: Option<String>,
}

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let t = param.val();
        self.shapes.push(t.dims().to_vec());
        match t.into_data().try_to_vec::<f32>() {
            Ok(values) => self.data.extend(values),
            Err(e) => {
                self.error.get_or_insert(format!("{e:?}"));
            }
        }
    }
}

struct Fill<'a> {
    shapes: &'a [Vec<usize>],
    data: &'a [f32],
    next: usize,
    offset: usize,
    device: Device,
    error: Option<String>,
}

impl ModuleMapper for Fill<'_> {
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let dims = param.val().dims();
        let Some(shape) = self.shapes.get(self.next) else {
            self.error
                .get_or_insert_with(|| "fewer parameters than the network has".into());
            return param;
        };
        self.next += 1;
        if shape.as_slice() != dims.as_slice() {
            self.error
                .get_or_insert_with(|| format!("parameter shape {shape:?}, network expects {dims:?}"));
            return param;
        }
        let n: usize = dims.iter().product();
        let Some(values) = self.data.get(self.offset..self.offset + n) else {
            self.error.get_or_insert_with(|| "truncated parameter data".into());
            return param;
        };
        self.offset += n;
        let device = self.device.clone();
        let values = values.to_vec();
        param.map(move |old| {
            let new = Tensor::<D>::from_data(TensorData::new(values, dims), &device);
            // Keep the parameter trainable on an autodiff device (resume).
            if old.is_require_grad() {
                new.require_grad()
            } else {
                new
            }
        })
    }
}

/// `training` with `notes` set in it (a non-object `training` is kept under `"training"`).
fn noted(training: &serde_json::Value, notes: &[(&str, serde_json::Value)]) -> serde_json::Value {
    if notes.is_empty() {
        return training.clone();
    }
    let mut object = match training {
        serde_json::Value::Object(map) => map.clone(),
        serde_json::Value::Null => serde_json::Map::new(),
        other => serde_json::Map::from_iter([("training".to_string(), other.clone())]),
    };
    for (key, value) in notes {
        object.insert((*key).to_string(), value.clone());
    }
    serde_json::Value::Object(object)
}

/// Writes `model` to `path` (atomically).
pub fn save_model(model: &DepthModel, path: &Path) -> Result<(), DepthError> {
    save_model_noting(model, &[], path)
}

/// [`save_model`] with `notes` added to (or replacing entries of) the header's training
/// object, e.g. the weights a fine-tuning started from; the model itself is not changed.
pub fn save_model_noting(
    model: &DepthModel,
    notes: &[(&str, serde_json::Value)],
    path: &Path,
) -> Result<(), DepthError> {
    let mut c = Collect {
        shapes: Vec::new(),
        data: Vec::new(),
        error: None,
    };
    model.net.visit(&mut c);
    if let Some(e) = c.error {
        return Err(DepthError::ReadBack(e));
    }
    let header = Header {
        version: VERSION,
        config: model.config,
        height: model.size.height,
        width: model.size.width,
        shapes: c.shapes,
        training: noted(&model.training, notes),
    };
    let mut bytes = format!("{MAGIC}\n").into_bytes();
    bytes.extend(
        serde_json::to_string(&header)
            .map_err(|e| DepthError::Options(e.to_string()))?
            .as_bytes(),
    );
    bytes.push(b'\n');
    for v in &c.data {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    depthmine_dataset::write_atomically(path, &bytes).map_err(|e| DepthError::Model {
        path: path.into(),
        message: e.to_string(),
    })
}

/// The training size must be one the network can run at: a multiple of 2^depth, at most
/// [`MAX_SIDE`] (a 0×0 size made `predict` panic, a huge one abort in allocation).
fn check_size(header: &Header, path: &Path) -> Result<(), DepthError> {
    let m = 1usize << header.config.depth;
    for (name, side) in [("height", header.height), ("width", header.width)] {
        if side < m || side > MAX_SIDE || !side.is_multiple_of(m) {
            return Err(DepthError::Model {
                path: path.into(),
                message: format!("training {name} {side} must be a multiple of {m} between {m} and {MAX_SIDE}"),
            });
        }
    }
    Ok(())
}

/// Reads a model file onto `device`.
pub fn load_model(path: &Path, device: &Device) -> Result<DepthModel, DepthError> {
    let bytes = std::fs::read(path).map_err(|e| DepthError::Io {
        path: path.into(),
        source: e,
    })?;
    model_from_bytes(&bytes, path, device)
}

/// [`load_model`] on a file's bytes; `path` names it in errors.
pub fn model_from_bytes(bytes: &[u8], path: &Path, device: &Device) -> Result<DepthModel, DepthError> {
    let bad = |message: String| DepthError::Model {
        path: path.into(),
        message,
    };
    let mut lines = bytes.splitn(3, |&b| b == b'\n');
    if lines.next() != Some(MAGIC.as_bytes()) {
        return Err(bad("not a depthmine depth model".into()));
    }
    let header: Header =
        serde_json::from_slice(lines.next().unwrap_or_default()).map_err(|e| bad(format!("bad header: {e}")))?;
    if header.version != VERSION {
        return Err(bad(format!(
            "version {} (this depthmine reads {VERSION})",
            header.version
        )));
    }
    header.config.validate().map_err(|e| match e {
        DepthError::Options(message) => bad(message),
        other => other,
    })?;
    check_size(&header, path)?;
    let body = lines.next().unwrap_or_default();
    let expected = header
        .shapes
        .iter()
        .try_fold(0usize, |sum, s| {
            s.iter()
                .try_fold(1usize, |n, &d| n.checked_mul(d))
                .and_then(|n| sum.checked_add(n))
        })
        .and_then(|n| n.checked_mul(4))
        .ok_or_else(|| bad("parameter shapes overflow".into()))?;
    if body.len() != expected {
        return Err(bad(format!(
            "{} bytes of parameters, the header's shapes need {expected}",
            body.len()
        )));
    }
    let data: Vec<f32> = body
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    if !data.iter().all(|v| v.is_finite()) {
        return Err(bad("non-finite weights".into()));
    }
    let mut fill = Fill {
        shapes: &header.shapes,
        data: &data,
        next: 0,
        offset: 0,
        device: device.clone(),
        error: None,
    };
    let net = Hourglass::new(&header.config, device).map(&mut fill);
    if let Some(e) = fill.error {
        return Err(bad(e));
    }
    if fill.next != header.shapes.len() || fill.offset != data.len() {
        return Err(bad("more parameters than the network has".into()));
    }
    Ok(DepthModel {
        net,
        config: header.config,
        size: InputSize {
            width: header.width,
            height: header.height,
        },
        training: header.training,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn saved_model(dir: &Path) -> (std::path::PathBuf, Vec<u8>) {
        saved_model_with(dir, true)
    }

    /// A fresh folder for one test (`name` keeps tests apart) and the plain CPU device.
    fn scratch(name: &str) -> (std::path::PathBuf, Device) {
        let dir = std::env::temp_dir().join(format!("depthmine-model-file-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        (dir, crate::cpu_device(false))
    }

    /// The smallest network (width 4, depth 1).
    fn tiny(row_channel: bool, row_prior: bool) -> HourglassConfig {
        HourglassConfig {
            width: 4,
            depth: 1,
            row_channel,
            row_prior,
        }
    }

    fn saved_model_with(dir: &Path, row_channel: bool) -> (std::path::PathBuf, Vec<u8>) {
        let device = crate::cpu_device(false);
        let config = tiny(row_channel, false);
        let model = DepthModel {
            net: Hourglass::new(&config, &device),
            config,
            size: InputSize { width: 16, height: 16 },
            training: serde_json::Value::Null,
        };
        let path = dir.join("m.dmd");
        save_model(&model, &path).expect("save");
        let bytes = std::fs::read(&path).expect("read");
        (path, bytes)
    }

    /// The header line rewritten by `edit`, the parameters kept.
    fn with_header(bytes: &[u8], edit: impl Fn(&mut serde_json::Value)) -> Vec<u8> {
        let mut parts = bytes.splitn(3, |&b| b == b'\n');
        let (magic, header, body) = (parts.next().unwrap(), parts.next().unwrap(), parts.next().unwrap());
        let mut h: serde_json::Value = serde_json::from_slice(header).unwrap();
        edit(&mut h);
        [magic, b"\n", h.to_string().as_bytes(), b"\n", body].concat()
    }

    /// Issue #12, finding 7: a 0×0 size panicked in `predict`, a huge one aborted in allocation.
    #[test]
    fn a_header_that_lies_is_an_error_not_a_panic() {
        let (dir, device) = scratch("lies");
        let (path, bytes) = saved_model(&dir);
        assert!(load_model(&path, &device).is_ok());
        type Edit = Box<dyn Fn(&mut serde_json::Value)>;
        let cases: [(&str, Edit); 4] = [
            ("zero size", Box::new(|h| h["height"] = 0.into())),
            ("huge size", Box::new(|h| h["width"] = 1_000_000_000usize.into())),
            (
                "overflowing shape",
                Box::new(|h| h["shapes"][0] = serde_json::json!([u64::MAX, 4])),
            ),
            (
                "extra shape",
                Box::new(|h| h["shapes"].as_array_mut().unwrap().push(serde_json::json!([3]))),
            ),
        ];
        for (what, edit) in cases {
            let bad = dir.join("bad.dmd");
            std::fs::write(&bad, with_header(&bytes, edit)).unwrap();
            let e = load_model(&bad, &device).expect_err(what).to_string();
            assert!(e.contains("bad.dmd"), "{what}: {e}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn notes_go_into_the_saved_training_object_only() {
        let (dir, device) = scratch("notes");
        let config = tiny(true, false);
        let model = DepthModel {
            net: Hourglass::new(&config, &device),
            config,
            size: InputSize { width: 16, height: 16 },
            training: serde_json::json!({"epochs": 3, "init": "old.dmd"}),
        };
        let path = dir.join("noted.dmd");
        save_model_noting(&model, &[("init", serde_json::json!("source.dmd"))], &path).expect("save");
        let loaded = load_model(&path, &device).expect("load");
        assert_eq!(loaded.training, serde_json::json!({"epochs": 3, "init": "source.dmd"}));
        assert_eq!(model.training["init"], "old.dmd", "the model itself is unchanged");
        // No notes: the training object as it is; a missing one becomes an object of the notes.
        save_model_noting(&model, &[], &path).expect("save");
        assert_eq!(load_model(&path, &device).expect("load").training, model.training);
        let bare = DepthModel {
            training: serde_json::Value::Null,
            ..model
        };
        save_model_noting(&bare, &[("init", serde_json::json!("s"))], &path).expect("save");
        assert_eq!(
            load_model(&path, &device).expect("load").training,
            serde_json::json!({"init": "s"})
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    /// Model files written before the row channel existed have no `row_channel` in their
    /// header: they are the published network, and load as one.
    #[test]
    fn a_header_without_the_row_channel_is_the_published_network() {
        let (dir, device) = scratch("row");
        let strip = |h: &mut serde_json::Value| {
            h["config"].as_object_mut().unwrap().remove("row_channel");
        };
        let (_, old) = saved_model_with(&dir, false);
        let path = dir.join("old.dmd");
        std::fs::write(&path, with_header(&old, strip)).unwrap();
        let m = load_model(&path, &device).expect("an old file loads");
        assert!(!m.config.row_channel);
        // A row-channel model's stem has one input channel more: without the flag its
        // parameters do not fit, and the error says so instead of loading garbage.
        let (_, new) = saved_model_with(&dir, true);
        std::fs::write(&path, with_header(&new, strip)).unwrap();
        let e = load_model(&path, &device).expect_err("shapes differ").to_string();
        assert!(e.contains("old.dmd"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }

    /// The row prior's gain is a parameter like any other: saved, loaded, and the loaded network
    /// computes what the saved one did.
    #[test]
    fn a_row_prior_model_round_trips_with_its_gain() {
        let (dir, device) = scratch("prior");
        let config = tiny(true, true);
        // A gain other than the initial one, so a load that ignored it would show.
        struct Scale;
        impl ModuleMapper for Scale {
            fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
                param.map(|t| if t.dims() == [1; D] { t * 3.0 } else { t })
            }
        }
        let net = Hourglass::new(&config, &device).map(&mut Scale);
        let model = DepthModel {
            net,
            config,
            size: InputSize { width: 16, height: 16 },
            training: serde_json::Value::Null,
        };
        let path = dir.join("prior.dmd");
        save_model(&model, &path).expect("save");
        let loaded = load_model(&path, &device).expect("load");
        assert!(loaded.config.row_prior);
        let image = Tensor::<4>::from_data(
            TensorData::new(
                (0..3 * 256).map(|i| (i % 7) as f32 / 7.0).collect::<Vec<f32>>(),
                [1, 3, 16, 16],
            ),
            &device,
        );
        let out = |m: &DepthModel| m.net.forward(image.clone()).into_data().try_to_vec::<f32>().unwrap();
        let (a, b) = (out(&model), out(&loaded));
        assert_eq!(a, b);
        // The head starts at zero: the output is the prior alone, 3 × the initial gain from
        // the top row's centre to the bottom row's (15/16 of the height apart).
        let span = a[0] - a[15 * 16];
        let expected = 3.0 * crate::ROW_PRIOR_INITIAL_GAIN * 15.0 / 16.0;
        assert!(
            (span - expected).abs() < 1e-5,
            "top − bottom {span}, expected {expected}"
        );
        // Without the flag the gain is one parameter too many: an error, not garbage.
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(
            &path,
            with_header(&bytes, |h| {
                h["config"].as_object_mut().unwrap().remove("row_prior");
            }),
        )
        .unwrap();
        assert!(load_model(&path, &device).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}

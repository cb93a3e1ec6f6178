//! The depth model file: a magic line, one JSON header line (format version, the network's
//! configuration, the training size, every parameter's shape in visiting order, provenance),
//! then the parameters as little-endian f32. Written atomically.

use std::path::Path;

use burn::module::{Module, ModuleMapper, ModuleVisitor, Param};
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::error::DepthError;
use crate::model::{Hourglass, HourglassConfig};

const MAGIC: &str = "depthmine-depth-model";
pub const VERSION: u32 = 1;

/// A network with what it needs to run.
#[derive(Debug, Clone)]
pub struct DepthModel {
    pub net: Hourglass,
    pub config: HourglassConfig,
    /// Training size (height, width): images are resized to it.
    pub size: (usize, usize),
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
}

impl ModuleVisitor for Collect {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        let t = param.val();
        self.shapes.push(t.dims().to_vec());
        self.data.extend(t.into_data().try_to_vec::<f32>().unwrap_or_default());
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

/// Writes `model` to `path` (atomically).
pub fn save_model(model: &DepthModel, path: &Path) -> Result<(), DepthError> {
    let mut c = Collect {
        shapes: Vec::new(),
        data: Vec::new(),
    };
    model.net.visit(&mut c);
    let header = Header {
        version: VERSION,
        config: model.config,
        height: model.size.0,
        width: model.size.1,
        shapes: c.shapes,
        training: model.training.clone(),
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
    depthmine_mine::fsutil::write_atomically(path, &bytes).map_err(|e| DepthError::Model {
        path: path.into(),
        message: e.to_string(),
    })
}

/// Reads a model file onto `device`.
pub fn load_model(path: &Path, device: &Device) -> Result<DepthModel, DepthError> {
    let bad = |message: String| DepthError::Model {
        path: path.into(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|e| DepthError::Io {
        path: path.into(),
        source: e,
    })?;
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
    header.config.validate().map_err(bad)?;
    let body = lines.next().unwrap_or_default();
    if body.len() % 4 != 0 {
        return Err(bad("truncated parameter data".into()));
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
        size: (header.height, header.width),
        training: header.training,
    })
}

//! Moving data between flat `f32` rows and tensors, and naming tensors for checkpoints.
use std::collections::BTreeMap;
use std::path::Path;

use tch::{Device, Kind, Tensor, nn};

use crate::error::{Error, Result};

/// A `[rows, width]` float tensor on `device` from row-major values.
pub fn rows(values: &[f32], width: usize, device: Device) -> Tensor {
    let n = values.len().checked_div(width).unwrap_or(0);
    Tensor::from_slice(values).reshape([n as i64, width as i64]).to_device(device)
}

/// The values of a float tensor, flattened, on the CPU.
pub fn to_vec(t: &Tensor) -> Vec<f32> {
    let flat = t.to_device(Device::Cpu).to_kind(Kind::Float).reshape([-1]);
    Vec::<f32>::try_from(&flat).expect("a float tensor converts to Vec<f32>")
}

/// Move every variable of `target` towards `source`: `t ← τ·t + (1 − τ)·s`.
pub fn polyak(target: &nn::VarStore, source: &nn::VarStore, tau: f64) {
    let src = source.variables();
    tch::no_grad(|| {
        for (name, mut t) in target.variables() {
            let s = &src[&name];
            let _ = t.lerp_(s, 1.0 - tau);
        }
    });
}

/// Add every variable of `vs` to `out` as `prefix.name`.
pub fn export(out: &mut BTreeMap<String, Tensor>, prefix: &str, vs: &nn::VarStore) {
    for (name, t) in vs.variables() {
        out.insert(format!("{prefix}.{name}"), t.shallow_clone());
    }
}

/// Copy the tensors saved under `prefix.` (read from checkpoint file `file`) into `vs`, which
/// must have exactly those variables with the same shapes; a missing or misshapen tensor is a
/// bad table ([`Error::Table`]).
pub fn import(saved: &BTreeMap<String, Tensor>, prefix: &str, vs: &nn::VarStore, file: &Path) -> Result<()> {
    let vars = vs.variables();
    tch::no_grad(|| {
        for (name, mut t) in vars {
            let key = format!("{prefix}.{name}");
            let s = saved
                .get(&key)
                .ok_or_else(|| Error::table(file, format!("checkpoint lacks tensor `{key}`")))?;
            if s.size() != t.size() {
                return Err(Error::table(
                    file,
                    format!(
                        "checkpoint tensor `{key}` has shape {:?}, the network needs {:?}",
                        s.size(),
                        t.size()
                    ),
                ));
            }
            t.copy_(&s.to_device(t.device()));
        }
        Ok(())
    })
}

/// Save named tensors to `path` (libtorch's format).
pub fn save(tensors: &BTreeMap<String, Tensor>, path: &Path) -> Result<()> {
    let named: Vec<(&str, Tensor)> =
        tensors.iter().map(|(k, v)| (k.as_str(), v.to_device(Device::Cpu))).collect();
    Tensor::save_multi(&named, path).map_err(|e| Error::caused(format!("cannot write {}", path.display()), e))
}

/// Load named tensors saved by [`save`].
pub fn load(path: &Path) -> Result<BTreeMap<String, Tensor>> {
    if !path.is_file() {
        return Err(Error::input(format!("{}: checkpoint file missing", path.display())));
    }
    let named = Tensor::load_multi(path)
        .map_err(|e| Error::table(path, format!("not a readable checkpoint: {e}")))?;
    Ok(named.into_iter().collect())
}

/// Whether every value of every tensor is finite.
pub fn all_finite(tensors: &BTreeMap<String, Tensor>) -> bool {
    tensors.values().all(|t| t.isfinite().all().int64_value(&[]) == 1)
}

/// The entries of `saved` under `prefix.`, with the prefix removed.
pub fn sub(saved: &BTreeMap<String, Tensor>, prefix: &str) -> BTreeMap<String, Tensor> {
    let p = format!("{prefix}.");
    saved.iter().filter_map(|(k, v)| k.strip_prefix(&p).map(|k| (k.to_string(), v.shallow_clone()))).collect()
}

/// Insert `entries` into `out` under `prefix.`.
pub fn insert_prefixed(out: &mut BTreeMap<String, Tensor>, prefix: &str, entries: BTreeMap<String, Tensor>) {
    out.extend(entries.into_iter().map(|(k, v)| (format!("{prefix}.{k}"), v)));
}

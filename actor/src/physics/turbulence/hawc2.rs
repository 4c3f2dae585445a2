//! HAWC2 / Mann binary box files (the layout hipersim writes and HAWC2 reads).
//!
//! A box directory holds `u.turb`, `v.turb`, `w.turb` — each `N1·N2·N3` little-endian `f32`
//! values, z fastest, then y, then x (a C-order `(Nx, Ny, Nz)` array, no header) — and
//! `box.json`, the [`BoxMeta`] (at least `n`, `dx_m`, `scale`). Files from other tools are
//! accepted by renaming them and writing a `box.json` such as
//! `{"n": [8192, 32, 32], "dx_m": [2.0, 4.0, 4.0], "scale": 1.0}`. Reading memory-maps the
//! component files and rejects a wrong size, a truncated file and any NaN or infinite value.

use memmap2::Mmap;
use rayon::prelude::*;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::checksum::checksum_hex;
use super::error::TurbulenceError;
use super::field::{BoxMeta, TurbulenceBox};
use super::samples::Samples;

/// Names of the component files, u, v, w.
pub const COMPONENT_FILES: [&str; 3] = ["u.turb", "v.turb", "w.turb"];
/// Name of the metadata file.
pub const META_FILE: &str = "box.json";

/// Writes `tbox` into `dir` (created if needed): three component files and `box.json` with the
/// checksums of the written samples.
pub fn write(tbox: &TurbulenceBox, dir: &Path) -> Result<(), TurbulenceError> {
    std::fs::create_dir_all(dir)
        .map_err(TurbulenceError::io(dir, "cannot create box directory"))?;
    let mut meta = tbox.meta().clone();
    meta.checksums = Some([0, 1, 2].map(|c| checksum_hex(tbox.component(c))));
    for (c, name) in COMPONENT_FILES.iter().enumerate() {
        let path = dir.join(name);
        let file = File::create(&path).map_err(TurbulenceError::io(&path, "cannot create"))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        for chunk in tbox.component(c).chunks(1 << 16) {
            let bytes: Vec<u8> = chunk.iter().flat_map(|v| v.to_le_bytes()).collect();
            out.write_all(&bytes)
                .map_err(TurbulenceError::io(&path, "write failed"))?;
        }
        out.flush()
            .map_err(TurbulenceError::io(&path, "write failed"))?;
    }
    let path = dir.join(META_FILE);
    let text = serde_json::to_string_pretty(&meta).expect("box metadata serialises");
    std::fs::write(&path, text + "\n").map_err(TurbulenceError::io(&path, "cannot write"))
}

/// Reads the metadata file of box directory `dir`.
pub fn read_meta(dir: &Path) -> Result<BoxMeta, TurbulenceError> {
    let path = dir.join(META_FILE);
    let text = std::fs::read_to_string(&path).map_err(TurbulenceError::io(&path, "cannot read"))?;
    serde_json::from_str(&text).map_err(|error| TurbulenceError::Meta { path, error })
}

/// Reads the box in `dir`, memory-mapped. With `verify_checksums`, checksums recorded in
/// `box.json` must match the data (a box without recorded checksums is then an error too).
pub fn read(dir: &Path, verify_checksums: bool) -> Result<TurbulenceBox, TurbulenceError> {
    let meta = read_meta(dir)?;
    let expected = meta.n.iter().product::<usize>();
    let mut components = Vec::with_capacity(3);
    for (c, name) in COMPONENT_FILES.iter().enumerate() {
        let path = dir.join(name);
        let samples = map_component(&path, expected, meta.n)?;
        if verify_checksums {
            let recorded = meta.checksums.as_ref().map(|s| s[c].as_str());
            let actual = checksum_hex(samples.as_slice());
            if recorded != Some(actual.as_str()) {
                return Err(TurbulenceError::File {
                    reason: format!(
                        "checksum {actual} does not match {} recorded in {META_FILE}",
                        recorded.unwrap_or("none")
                    ),
                    path,
                });
            }
        }
        components.push(samples);
    }
    let components: [Samples; 3] = components
        .try_into()
        .unwrap_or_else(|_| unreachable!("one entry per component file"));
    TurbulenceBox::from_parts(meta, components).map_err(|e| TurbulenceError::File {
        path: dir.to_path_buf(),
        reason: format!("bad box: {e}"),
    })
}

/// Maps one component file, checking its size and that every value is finite.
fn map_component(
    path: &PathBuf,
    expected: usize,
    n: [usize; 3],
) -> Result<Samples, TurbulenceError> {
    let bad_file = |reason: String| TurbulenceError::File {
        path: path.clone(),
        reason,
    };
    let file = File::open(path).map_err(TurbulenceError::io(path, "cannot open"))?;
    let bytes = file
        .metadata()
        .map_err(TurbulenceError::io(path, "cannot stat"))?
        .len() as usize;
    let want = 4 * expected;
    if bytes < want {
        return Err(bad_file(format!(
            "truncated: {bytes} bytes, expected {want} (n = {n:?} float32 values)"
        )));
    }
    if bytes != want {
        return Err(bad_file(format!(
            "bad size: {bytes} bytes, expected {want} (n = {n:?} float32 values)"
        )));
    }
    // SAFETY: the file is opened read-only and treated as immutable while mapped; a box directory
    // must not be rewritten by another process while a box from it is in use.
    let map =
        unsafe { Mmap::map(&file) }.map_err(TurbulenceError::io(path, "cannot memory-map"))?;
    let samples = Samples::mapped(map).map_err(|e| bad_file(e.to_string()))?;
    if let Some(i) = samples
        .as_slice()
        .par_iter()
        .position_first(|v| !v.is_finite())
    {
        let (ix, iy, iz) = (i / (n[1] * n[2]), (i / n[2]) % n[1], i % n[2]);
        return Err(bad_file(format!(
            "value {} at index {i} (x {ix}, y {iy}, z {iz}) is not finite",
            samples.as_slice()[i]
        )));
    }
    Ok(samples)
}

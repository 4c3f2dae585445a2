//! HAWC2 / Mann binary box files (the layout hipersim writes and HAWC2 reads).
//!
//! A box directory holds `u.turb`, `v.turb`, `w.turb` — each `N1·N2·N3` little-endian `f32`
//! values, z fastest, then y, then x (a C-order `(Nx, Ny, Nz)` array, no header) — and
//! `box.json`, the [`BoxMeta`] (at least `n`, `dx_m`, `scale`). Files from other tools are
//! accepted by renaming them and writing a `box.json` such as
//! `{"n": [8192, 32, 32], "dx_m": [2.0, 4.0, 4.0], "scale": 1.0}`. Reading memory-maps the
//! component files and rejects a wrong size, a truncated file and any NaN or infinite value.

use anyhow::Context;
use memmap2::Mmap;
use rayon::prelude::*;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::checksum::checksum_hex;
use super::field::{BoxMeta, TurbulenceBox};
use super::samples::Samples;

/// Names of the component files, u, v, w.
pub const COMPONENT_FILES: [&str; 3] = ["u.turb", "v.turb", "w.turb"];
/// Name of the metadata file.
pub const META_FILE: &str = "box.json";

/// Writes `tbox` into `dir` (created if needed): three component files and `box.json` with the
/// checksums of the written samples.
pub fn write(tbox: &TurbulenceBox, dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{}: cannot create box directory", dir.display()))?;
    let mut meta = tbox.meta().clone();
    meta.checksums = Some([0, 1, 2].map(|c| checksum_hex(tbox.component(c))));
    for (c, name) in COMPONENT_FILES.iter().enumerate() {
        let path = dir.join(name);
        let file =
            File::create(&path).with_context(|| format!("{}: cannot create", path.display()))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        for chunk in tbox.component(c).chunks(1 << 16) {
            let bytes: Vec<u8> = chunk.iter().flat_map(|v| v.to_le_bytes()).collect();
            out.write_all(&bytes)
                .with_context(|| format!("{}: write failed", path.display()))?;
        }
        out.flush()
            .with_context(|| format!("{}: write failed", path.display()))?;
    }
    let path = dir.join(META_FILE);
    let text = serde_json::to_string_pretty(&meta)?;
    std::fs::write(&path, text + "\n").with_context(|| format!("{}: cannot write", path.display()))
}

/// Reads the metadata file of box directory `dir`.
pub fn read_meta(dir: &Path) -> anyhow::Result<BoxMeta> {
    let path = dir.join(META_FILE);
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: line {}: {e}", path.display(), e.line()))
}

/// Reads the box in `dir`, memory-mapped. With `verify_checksums`, checksums recorded in
/// `box.json` must match the data (a box without recorded checksums is then an error too).
pub fn read(dir: &Path, verify_checksums: bool) -> anyhow::Result<TurbulenceBox> {
    let meta = read_meta(dir)?;
    let expected = meta.n.iter().product::<usize>();
    let mut components = Vec::with_capacity(3);
    for (c, name) in COMPONENT_FILES.iter().enumerate() {
        let path = dir.join(name);
        let samples = map_component(&path, expected, meta.n)?;
        if verify_checksums {
            let recorded = meta.checksums.as_ref().map(|s| s[c].as_str());
            let actual = checksum_hex(samples.as_slice());
            anyhow::ensure!(
                recorded == Some(actual.as_str()),
                "{}: checksum {actual} does not match {} recorded in {META_FILE}",
                path.display(),
                recorded.unwrap_or("none")
            );
        }
        components.push(samples);
    }
    let components: [Samples; 3] = components
        .try_into()
        .map_err(|_| anyhow::anyhow!("three components"))?;
    TurbulenceBox::from_parts(meta, components)
        .with_context(|| format!("{}: bad box", dir.display()))
}

/// Maps one component file, checking its size and that every value is finite.
fn map_component(path: &PathBuf, expected: usize, n: [usize; 3]) -> anyhow::Result<Samples> {
    let file = File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    let bytes = file
        .metadata()
        .with_context(|| format!("{}: cannot stat", path.display()))?
        .len() as usize;
    let want = 4 * expected;
    anyhow::ensure!(
        bytes >= want,
        "{}: truncated: {bytes} bytes, expected {want} (n = {n:?} float32 values)",
        path.display()
    );
    anyhow::ensure!(
        bytes == want,
        "{}: bad size: {bytes} bytes, expected {want} (n = {n:?} float32 values)",
        path.display()
    );
    // SAFETY: the file is opened read-only and treated as immutable while mapped; a box directory
    // must not be rewritten by another process while a box from it is in use.
    let map = unsafe { Mmap::map(&file) }
        .with_context(|| format!("{}: cannot memory-map", path.display()))?;
    let samples = Samples::mapped(map).with_context(|| format!("{}", path.display()))?;
    if let Some(i) = samples
        .as_slice()
        .par_iter()
        .position_first(|v| !v.is_finite())
    {
        let (ix, iy, iz) = (i / (n[1] * n[2]), (i / n[2]) % n[1], i % n[2]);
        anyhow::bail!(
            "{}: value {} at index {i} (x {ix}, y {iy}, z {iz}) is not finite",
            path.display(),
            samples.as_slice()[i]
        );
    }
    Ok(samples)
}

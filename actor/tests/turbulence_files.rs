//! HAWC2 box files and the box library cache: exact round trip, clear errors on bad files, and a
//! cache that is verified on every hit.

use actor::physics::progress::Silent;
use actor::physics::turbulence::library::{box_id, box_seed, load_or_generate};
use actor::physics::turbulence::{hawc2, BoxLibrary, BoxSpec, MismatchPolicy, Role, TurbulenceBox};

fn tiny(seed: u64) -> BoxSpec {
    BoxSpec {
        n: [64, 8, 4],
        seed,
        ..BoxSpec::default()
    }
}

/// A folder path inside a fresh temporary folder (created by the code under test).
fn scratch(tmp: &tempfile::TempDir) -> std::path::PathBuf {
    tmp.path().join("box")
}

fn bits(b: &TurbulenceBox) -> Vec<Vec<u32>> {
    (0..3)
        .map(|c| b.component(c).iter().map(|v| v.to_bits()).collect())
        .collect()
}

#[test]
fn hawc2_round_trip_is_exact() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = scratch(&tmp);
    let original = TurbulenceBox::generate(&tiny(1)).unwrap();
    hawc2::write(&original, &dir).unwrap();
    for (c, name) in hawc2::COMPONENT_FILES.iter().enumerate() {
        let bytes = std::fs::read(dir.join(name)).unwrap();
        assert_eq!(bytes.len(), 4 * 64 * 8 * 4);
        // Little-endian f32, z fastest: the value at (i, j, k) = (2, 3, 1).
        let idx = (2 * 8 + 3) * 4 + 1;
        let v = f32::from_le_bytes(bytes[4 * idx..4 * idx + 4].try_into().unwrap());
        assert_eq!(v.to_bits(), original.component(c)[idx].to_bits());
    }
    let back = hawc2::read(&dir, true).unwrap();
    assert!(back.is_mapped());
    assert_eq!(bits(&back), bits(&original));
    assert_eq!(back.meta().spec, original.meta().spec);
    assert_eq!(back.meta().scale, original.meta().scale);
}

#[test]
fn bad_box_files_give_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = scratch(&tmp);
    hawc2::write(&TurbulenceBox::generate(&tiny(2)).unwrap(), &dir).unwrap();
    let err = |dir: &std::path::Path| format!("{:#}", hawc2::read(dir, false).unwrap_err());
    let u = dir.join("u.turb");
    let good = std::fs::read(&u).unwrap();

    std::fs::write(&u, &good[..good.len() - 100]).unwrap();
    let e = err(&dir);
    assert!(e.contains("u.turb") && e.contains("truncated"), "{e}");

    let mut longer = good.clone();
    longer.extend_from_slice(&[0, 0]);
    std::fs::write(&u, &longer).unwrap();
    let e = err(&dir);
    assert!(
        e.contains("bad size") && e.contains("8194 bytes") && e.contains("expected 8192"),
        "{e}"
    );

    let mut nan = good.clone();
    nan[40..44].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&u, &nan).unwrap();
    let e = err(&dir);
    assert!(
        e.contains("u.turb") && e.contains("index 10") && e.contains("not finite"),
        "{e}"
    );

    std::fs::write(&u, &good).unwrap();
    std::fs::write(
        dir.join("box.json"),
        "{\n  \"n\": [64, 8, 4],\n  \"dx_m\": \"wide\"\n}",
    )
    .unwrap();
    let e = err(&dir);
    assert!(e.contains("box.json") && e.contains("line 3"), "{e}");
}

#[test]
fn foreign_boxes_need_only_grid_and_scale() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = scratch(&tmp);
    std::fs::create_dir_all(&dir).unwrap();
    let n = 4 * 2 * 2;
    for (c, name) in hawc2::COMPONENT_FILES.iter().enumerate() {
        let bytes: Vec<u8> = (0..n)
            .flat_map(|i| ((i + 100 * c) as f32).to_le_bytes())
            .collect();
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    std::fs::write(
        dir.join("box.json"),
        r#"{"n": [4, 2, 2], "dx_m": [1.0, 2.0, 3.0], "scale": 1.0}"#,
    )
    .unwrap();
    let b = hawc2::read(&dir, false).unwrap();
    // (x, y, z) = (1, 2, 3) m is grid point (1, 1, 1): index (1·2 + 1)·2 + 1 = 7.
    assert_eq!(b.velocity_at(1.0, 2.0, 3.0), [7.0, 107.0, 207.0]);
    assert!(
        hawc2::read(&dir, true).is_err(),
        "checksum verification needs recorded checksums"
    );
}

#[test]
fn library_seeds_are_distinct_and_stable() {
    let seeds: Vec<u64> = (0..10)
        .map(|i| box_seed(42, Role::Training, i))
        .chain((0..6).map(|i| box_seed(42, Role::Evaluation, i)))
        .collect();
    let mut unique = seeds.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), 16);
    assert_eq!(seeds[0], box_seed(42, Role::Training, 0));
    assert_ne!(seeds[0], box_seed(43, Role::Training, 0));
    assert_ne!(
        box_id(&tiny(1)),
        box_id(&BoxSpec {
            target_ti: 0.06,
            ..tiny(1)
        })
    );
}

#[test]
fn library_caches_maps_and_verifies_boxes() {
    let tmp = tempfile::tempdir().unwrap();
    let cache = scratch(&tmp);
    let template = tiny(0);
    let lib = BoxLibrary::open_sized(&cache, 7, &template, MismatchPolicy::Error, [2, 1], &Silent)
        .unwrap();
    assert_eq!((lib.training().len(), lib.evaluation().len()), (2, 1));
    assert!(lib.training().iter().all(|b| b.is_mapped()));
    let first = bits(&lib.training()[0]);
    let spec0 = lib.training()[0].meta().spec.unwrap();
    assert_eq!(spec0.seed, box_seed(7, Role::Training, 0));
    assert_eq!(
        first,
        bits(&TurbulenceBox::generate(&spec0).unwrap()),
        "cached box differs from a fresh one"
    );
    drop(lib);

    // A hit reuses the stored files (no rewrite).
    let entry = cache.join(box_id(&spec0));
    let stamp = std::fs::metadata(entry.join("u.turb"))
        .unwrap()
        .modified()
        .unwrap();
    let again = load_or_generate(&cache, &spec0, MismatchPolicy::Error, &Silent).unwrap();
    assert_eq!(bits(&again), first);
    assert_eq!(
        std::fs::metadata(entry.join("u.turb"))
            .unwrap()
            .modified()
            .unwrap(),
        stamp
    );
    drop(again);

    // One flipped bit is caught by the checksum: an error, or a regenerated, identical box.
    let mut bytes = std::fs::read(entry.join("v.turb")).unwrap();
    bytes[1000] ^= 0x01;
    std::fs::write(entry.join("v.turb"), &bytes).unwrap();
    let e = format!(
        "{:#}",
        load_or_generate(&cache, &spec0, MismatchPolicy::Error, &Silent).unwrap_err()
    );
    assert!(
        e.contains("v.turb") && e.contains("checksum") && e.contains(&box_id(&spec0)),
        "{e}"
    );
    let fixed = load_or_generate(&cache, &spec0, MismatchPolicy::Regenerate, &Silent).unwrap();
    assert_eq!(bits(&fixed), first);

    // Recorded parameters that differ from the request are a mismatch too.
    let meta_path = entry.join("box.json");
    let text = std::fs::read_to_string(&meta_path)
        .unwrap()
        .replace("\"gamma\": 3.9", "\"gamma\": 3.0");
    std::fs::write(&meta_path, text).unwrap();
    let e = format!(
        "{:#}",
        load_or_generate(&cache, &spec0, MismatchPolicy::Error, &Silent).unwrap_err()
    );
    assert!(e.contains("parameters") && e.contains("differ"), "{e}");
}

//! `actor` and `common` never link libtorch: actor images stay small and start fast.

use integration_tests::workspace_binary;

#[test]
fn actor_binary_has_no_libtorch_in_its_dynamic_section() {
    let bytes = std::fs::read(workspace_binary("actor")).expect("read actor binary");
    for needle in [&b"libtorch"[..], b"libc10", b"libgomp"] {
        assert!(
            !bytes.windows(needle.len()).any(|w| w == needle),
            "the actor binary mentions {}",
            String::from_utf8_lossy(needle)
        );
    }
}

#[test]
fn cargo_tree_of_actor_and_common_has_no_tch() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    for package in ["actor", "common"] {
        let output = std::process::Command::new(env!("CARGO"))
            .args(["tree", "--offline", "-e", "normal,build", "-p", package])
            .current_dir(root)
            .output()
            .expect("run cargo tree");
        assert!(
            output.status.success(),
            "cargo tree failed: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let tree = String::from_utf8_lossy(&output.stdout);
        assert!(
            tree.contains(package),
            "unexpected cargo tree output: {tree}"
        );
        for forbidden in ["tch v", "torch-sys v"] {
            assert!(
                !tree.contains(forbidden),
                "{package} depends on {forbidden}:\n{tree}"
            );
        }
    }
}

#[test]
fn learner_binary_does_link_libtorch() {
    // The counter-check: the scan above would find libtorch if it were there.
    let bytes = std::fs::read(workspace_binary("learner")).expect("read learner binary");
    assert!(bytes.windows(8).any(|w| w == b"libtorch"));
}

//! No import cycles: in every crate of the workspace, the files form a hierarchy in which a file
//! never depends, directly or around a loop, on a file that depends on it, and within every folder
//! the child modules form a downward chain (no module depends, through any of its files, on a
//! sibling that depends on it). A cycle found is printed with the paths that make each step.

use std::path::Path;

use integration_tests::import_graph::ImportGraph;

#[test]
fn no_file_imports_itself_around_a_loop() {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the tests crate sits in the workspace");
    let mut cycles = Vec::new();
    let mut files = 0;
    for krate in ["common", "actor", "learner", "tests"] {
        for root in ["lib.rs", "main.rs"] {
            let root = workspace.join(krate).join("src").join(root);
            if !root.exists() {
                continue;
            }
            let graph = ImportGraph::read(&root).expect("crate sources readable");
            files += graph.files().len();
            cycles.extend(graph.cycles());
            cycles.extend(graph.module_cycles());
        }
    }
    assert!(
        files > 100,
        "only {files} files found: is the workspace layout as expected?"
    );
    assert!(cycles.is_empty(), "import cycles:\n{}", cycles.join("\n"));
}

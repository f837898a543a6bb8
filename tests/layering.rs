//! The library's modules in layers, with no import circles: every `crate::` path in `src/`
//! (imports and inline paths, comments ignored) must point to a module of a lower layer than
//! its own, and inside each module folder the files must import each other without a
//! circle. A new back-import fails here with the file and the line that makes it.
//!
//! The order, bottom up (a module may use only what is below it):

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const LAYERS: &[&[&str]] = &[
    // Leaves: errors and settings, the integer hashes, colour.
    &["error", "progress", "hash", "defaults", "colour"],
    &["budget"],
    &["field"],
    &["image_io", "analysis"],
    &["lut"],
    // The noise: spectra and their tables, then the sparse-convolution noise.
    &["spectrum"],
    &["noise"],
    // Surfaces: meshes and their loaders, then what varies over them.
    &["mesh"],
    &["maps", "contrast"],
    &["layers"],
    // The CPU renderer and the fragment logic, then a mesh and settings to images.
    &["render"],
    &["shading"],
    &["pipeline"],
    // Clients of the pipeline: the GPU path, glTF bake, the image-space toolkit, diffs.
    &["gpu", "bake", "fourier", "diff"],
    &["export", "authoring", "plots"],
];

/// The module of `src/` a file belongs to (its first path component, without `.rs`).
fn top_module(src: &Path, file: &Path) -> String {
    let first = file.strip_prefix(src).unwrap().components().next().unwrap();
    let name = first.as_os_str().to_string_lossy();
    name.strip_suffix(".rs").unwrap_or(&name).to_string()
}

/// The Rust files under `dir`, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

/// `text` without `//` comments (doc comments included) and string literals' contents.
fn code_of(text: &str) -> Vec<String> {
    text.lines()
        .map(|line| {
            let mut out = String::new();
            let mut in_string = false;
            let mut chars = line.chars().peekable();
            while let Some(c) = chars.next() {
                match c {
                    '"' => in_string = !in_string,
                    '\\' if in_string => {
                        chars.next();
                    }
                    '/' if !in_string && chars.peek() == Some(&'/') => break,
                    _ if in_string => {}
                    _ => out.push(c),
                }
            }
            out
        })
        .collect()
}

/// The names a `crate::` path on `line` reaches: `crate::a::..` and `crate::{a, b::..}`.
fn crate_targets(line: &str) -> Vec<String> {
    let mut targets = Vec::new();
    for (at, _) in line.match_indices("crate::") {
        if at > 0 && line[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_') {
            continue; // e.g. `gabornorm_crate::`
        }
        let rest = &line[at + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 0;
            let mut item = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        targets.push(item.trim().to_string());
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                if depth == 0 {
                    item.push(c);
                }
            }
            targets.push(item.trim().to_string());
        } else {
            targets.push(rest.to_string());
        }
    }
    targets
        .into_iter()
        .filter_map(|t| {
            let name: String = t
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            (!name.is_empty()).then_some(name)
        })
        .collect()
}

struct Import {
    from: String,
    to: String,
    file: PathBuf,
    line: usize,
}

/// Every `crate::` import between two different top-level modules of `src`.
fn imports(src: &Path) -> Vec<Import> {
    let modules: BTreeSet<String> = LAYERS
        .iter()
        .flat_map(|l| l.iter())
        .map(|m| m.to_string())
        .collect();
    let mut out = Vec::new();
    for file in rust_files(src) {
        let from = top_module(src, &file);
        if from == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        for (n, line) in code_of(&text).iter().enumerate() {
            for to in crate_targets(line) {
                // Items re-exported at the root (`crate::Error`) belong to `error`.
                let to = if modules.contains(&to) {
                    to
                } else {
                    "error".to_string()
                };
                if to != from {
                    out.push(Import {
                        from: from.clone(),
                        to,
                        file: file.clone(),
                        line: n + 1,
                    });
                }
            }
        }
    }
    out
}

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The violations of the declared order among `imports`.
fn violations(imports: &[Import]) -> Vec<String> {
    imports
        .iter()
        .filter_map(|i| match (layer_of(&i.from), layer_of(&i.to)) {
            (Some(a), Some(b)) if b < a => None,
            (Some(_), Some(_)) => Some(format!(
                "{}:{}: `{}` imports `{}`, which is not below it",
                i.file
                    .strip_prefix(env!("CARGO_MANIFEST_DIR"))
                    .unwrap_or(&i.file)
                    .display(),
                i.line,
                i.from,
                i.to
            )),
            (None, _) => Some(format!(
                "{}: module `{}` is in no layer",
                i.file.display(),
                i.from
            )),
            (_, None) => Some(format!(
                "{}: module `{}` is in no layer",
                i.file.display(),
                i.to
            )),
        })
        .collect()
}

/// A circle among the files of one module folder (`super::` and `crate::m::x` imports
/// between siblings), if any.
fn file_circles(src: &Path) -> Vec<String> {
    let mut found = Vec::new();
    for folder in std::fs::read_dir(src).unwrap().map(|e| e.unwrap().path()) {
        if !folder.is_dir() {
            continue;
        }
        let module = folder.file_name().unwrap().to_string_lossy().into_owned();
        let siblings: BTreeSet<String> = std::fs::read_dir(&folder)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter_map(|p| {
                let name = p.file_stem()?.to_string_lossy().into_owned();
                (name != "mod").then_some(name)
            })
            .collect();
        let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for sibling in &siblings {
            let file = [
                folder.join(format!("{sibling}.rs")),
                folder.join(sibling).join("mod.rs"),
            ]
            .into_iter()
            .find(|p| p.is_file());
            let Some(file) = file else { continue };
            let text = std::fs::read_to_string(&file).unwrap();
            for line in code_of(&text) {
                let prefixed = [format!("crate::{module}::"), "super::".to_string()];
                for prefix in &prefixed {
                    for (at, _) in line.match_indices(prefix.as_str()) {
                        let rest = &line[at + prefix.len()..];
                        let mut names: Vec<String> = Vec::new();
                        if let Some(group) = rest.strip_prefix('{') {
                            names.extend(group.split(',').map(|s| s.trim().to_string()));
                        } else {
                            names.push(rest.to_string());
                        }
                        for name in names {
                            let name: String = name
                                .chars()
                                .take_while(|c| c.is_alphanumeric() || *c == '_')
                                .collect();
                            if siblings.contains(&name) && &name != sibling {
                                edges.entry(sibling.clone()).or_default().insert(name);
                            }
                        }
                    }
                }
            }
        }
        // Depth-first search for a back edge.
        fn visit(
            node: &str,
            edges: &BTreeMap<String, BTreeSet<String>>,
            path: &mut Vec<String>,
            done: &mut BTreeSet<String>,
        ) -> Option<Vec<String>> {
            if let Some(at) = path.iter().position(|p| p == node) {
                let mut circle = path[at..].to_vec();
                circle.push(node.to_string());
                return Some(circle);
            }
            if done.contains(node) {
                return None;
            }
            path.push(node.to_string());
            for next in edges.get(node).into_iter().flatten() {
                if let Some(c) = visit(next, edges, path, done) {
                    return Some(c);
                }
            }
            path.pop();
            done.insert(node.to_string());
            None
        }
        let mut done = BTreeSet::new();
        for start in edges.keys() {
            if let Some(circle) = visit(start, &edges, &mut Vec::new(), &mut done) {
                found.push(format!("src/{module}/: {}", circle.join(" -> ")));
                break;
            }
        }
    }
    found
}

#[test]
fn the_library_imports_only_downwards() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let imports = imports(&src);
    assert!(imports.len() > 100, "only {} imports found", imports.len());
    let problems = violations(&imports);
    assert!(problems.is_empty(), "\n{}", problems.join("\n"));
    // Every module of src/ is placed in a layer, and every layer's module exists.
    for module in LAYERS.iter().flat_map(|l| l.iter()) {
        assert!(
            src.join(format!("{module}.rs")).is_file() || src.join(module).is_dir(),
            "{module} of tests/layering.rs is not a module of src/"
        );
    }
    for entry in std::fs::read_dir(&src).unwrap() {
        let name = top_module(&src, &entry.unwrap().path());
        assert!(
            name == "lib" || layer_of(&name).is_some(),
            "src/{name} is in no layer of tests/layering.rs"
        );
    }
}

#[test]
fn no_module_folder_has_an_import_circle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let circles = file_circles(&src);
    assert!(circles.is_empty(), "\n{}", circles.join("\n"));
}

#[test]
fn the_check_catches_a_back_import() {
    // The check itself: a lower module naming a higher one, on one line, and a circle.
    let lines =
        code_of("use crate::pipeline::JobSettings; // crate::gpu\nlet s = \"crate::bake\";");
    let targets: Vec<String> = lines.iter().flat_map(|l| crate_targets(l)).collect();
    assert_eq!(targets, ["pipeline"]);
    let back = Import {
        from: "noise".into(),
        to: "pipeline".into(),
        file: "src/noise/mod.rs".into(),
        line: 1,
    };
    assert_eq!(violations(&[back]).len(), 1);
    let sideways = Import {
        from: "gpu".into(),
        to: "bake".into(),
        file: "src/gpu/mod.rs".into(),
        line: 1,
    };
    assert_eq!(violations(&[sideways]).len(), 1, "same layer is refused");
    assert_eq!(
        crate_targets("use crate::{mesh::Mesh, noise::{A, B}};"),
        ["mesh", "noise"]
    );
}

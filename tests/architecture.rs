//! The code's shape, checked (ARCHITECTURE.md): no import circles between the modules of `src/` or of
//! `coupling/src/` (a module names another by `crate::<path>`; a layer's files are modules of their own, a
//! folder deeper down such as `src/dem/contact/` is one module; the unit tests after `#[cfg(test)]` and comments
//! are left out), the layers of `src/` depend one way, and the fluid crate never names the DEM.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Every `.rs` file under `root`, with its path relative to `root`.
fn rust_files(root: &Path) -> Vec<std::path::PathBuf> {
    let mut files = vec![];
    let mut dirs = vec![root.to_path_buf()];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// The code of a file without its unit tests (after `#[cfg(test)]`) and without `//` comments.
fn code_of(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let code = text.split("#[cfg(test)]").next().unwrap();
    code.lines()
        .map(|l| l.split("//").next().unwrap())
        .collect::<Vec<_>>()
        .join("\n")
}

/// The module a file belongs to: `a` for `a.rs` or `a/…` when `a` is a plain module, `a/b` for a file in a
/// folder `a` that holds modules of its own (`src/app/run.rs` is `app/run`, `src/app/verify/bond.rs` is
/// `app/verify`, `src/app/mod.rs` is `app`).
fn module_of(rel: &Path, folders: &BTreeSet<String>) -> String {
    let parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if parts.len() >= 2 && folders.contains(&parts[0]) && parts[1] != "mod" {
        format!("{}/{}", parts[0], parts[1])
    } else {
        parts[0].clone()
    }
}

/// The folders directly under a crate's `src` that hold a `mod.rs`: their files are modules of their own (the
/// layers `src/dem/`, `src/fluid/`, `src/app/`; the concerns of `coupling/src/`); a folder deeper down is one
/// module (`src/dem/contact/`).
fn layer_folders(root: &Path) -> BTreeSet<String> {
    std::fs::read_dir(root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir() && p.join("mod.rs").is_file())
        .map(|p| p.file_name().unwrap().to_string_lossy().to_string())
        .collect()
}

/// Every module of a crate's `src` folder and the modules it names (`crate::a::b`, `use crate::{a, b}`,
/// `super::b` from a layer's module).
fn module_graph(root: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let folders = layer_folders(root);
    let files = rust_files(root);
    let mut modules: BTreeSet<String> = BTreeSet::new();
    for f in &files {
        let rel = f.strip_prefix(root).unwrap();
        let m = module_of(rel, &folders);
        if m != "lib" && m != "main" {
            modules.insert(m);
        }
    }
    // `a::b` is module `a/b` where that exists, else `a`
    let resolve = |a: &str, b: &str| -> String {
        let ab = format!("{a}/{b}");
        if modules.contains(&ab) {
            ab
        } else {
            a.to_string()
        }
    };
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut graph: BTreeMap<String, BTreeSet<String>> = modules.iter().map(|m| (m.clone(), BTreeSet::new())).collect();
    for f in &files {
        let rel = f.strip_prefix(root).unwrap();
        let module = module_of(rel, &folders);
        if module == "lib" || module == "main" {
            continue;
        }
        let code = code_of(f);
        let mut named = BTreeSet::new();
        for part in code.split("crate::").skip(1) {
            let a = ident(part);
            let rest = &part[a.len()..];
            let b = rest.strip_prefix("::").map(ident).unwrap_or_default();
            if !a.is_empty() {
                named.insert(resolve(&a, &b));
            }
        }
        // `use crate::{a, b::c}`
        for part in code.split("use crate::{").skip(1) {
            let list = part.split('}').next().unwrap_or("");
            for item in list.split(',') {
                let item = item.trim();
                let a = ident(item);
                let b = item[a.len()..].strip_prefix("::").map(ident).unwrap_or_default();
                if !a.is_empty() {
                    named.insert(resolve(&a, &b));
                }
            }
        }
        // `super::b` from `layer/x.rs` (a sibling in the layer)
        if let Some((layer, _)) = module.split_once('/') {
            if rel.components().count() == 2 {
                for part in code.split("super::").skip(1) {
                    let b = ident(part);
                    if !b.is_empty() {
                        named.insert(resolve(layer, &b));
                    }
                }
            }
        }
        named.remove(&module);
        graph.get_mut(&module).unwrap().extend(named);
    }
    graph
}

/// The import circles of a graph (its strongly connected components of more than one module).
fn circles(graph: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    // Kosaraju: finish order on the graph, then components on the reversed graph
    fn visit<'a>(
        v: &'a str,
        g: &'a BTreeMap<String, BTreeSet<String>>,
        seen: &mut BTreeSet<&'a str>,
        out: &mut Vec<&'a str>,
    ) {
        if !seen.insert(v) {
            return;
        }
        for w in g.get(v).into_iter().flatten() {
            if g.contains_key(w.as_str()) {
                visit(w, g, seen, out);
            }
        }
        out.push(v);
    }
    let mut order = vec![];
    let mut seen = BTreeSet::new();
    for v in graph.keys() {
        visit(v, graph, &mut seen, &mut order);
    }
    let mut reversed: BTreeMap<String, BTreeSet<String>> = graph.keys().map(|k| (k.clone(), BTreeSet::new())).collect();
    for (v, ws) in graph {
        for w in ws.iter().filter(|w| graph.contains_key(w.as_str())) {
            reversed.get_mut(w).unwrap().insert(v.clone());
        }
    }
    let mut seen = BTreeSet::new();
    let mut found = vec![];
    for v in order.into_iter().rev() {
        let mut comp = vec![];
        visit(v, &reversed, &mut seen, &mut comp);
        if comp.len() > 1 {
            let mut c: Vec<String> = comp.into_iter().map(String::from).collect();
            c.sort();
            found.push(c);
        }
    }
    found
}

#[test]
fn no_module_imports_itself_through_others() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for krate in ["src", "coupling/src"] {
        let graph = module_graph(&root.join(krate));
        assert!(graph.len() > 10, "{krate}: {} modules read", graph.len());
        if krate == "src" {
            // the layers' modules are told apart (a circle inside `app` is found)
            assert!(
                graph.contains_key("app/run") && graph.contains_key("dem/world"),
                "{:?}",
                graph.keys()
            );
        }
        let c = circles(&graph);
        assert!(c.is_empty(), "{krate}: import circles {c:?}");
    }
    // the check itself finds a circle
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    g.insert("a".into(), ["b".to_string()].into());
    g.insert("b".into(), ["c".to_string()].into());
    g.insert("c".into(), ["a".to_string()].into());
    g.insert("d".into(), ["a".to_string()].into());
    assert_eq!(circles(&g), vec![vec!["a".to_string(), "b".into(), "c".into()]]);
}

#[test]
fn the_fluid_crate_never_names_the_dem() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("coupling");
    let manifest = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    let deps = manifest.split("[dependencies]").nth(1).unwrap_or("");
    assert!(
        !deps.lines().any(|l| l.trim_start().starts_with("seepdem")),
        "coupling/Cargo.toml depends on seepdem"
    );
    let graph = module_graph(&root.join("src"));
    assert!(graph.len() > 10);
    for p in rust_files(&root.join("src")) {
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(!text.contains("seepdem::"), "{} names the seepdem crate", p.display());
    }
}

/// The layers of `src/` depend one way: the engine (`dem`) names neither the fluid coupling nor the application,
/// and knows none of the application's things (a tunnel, a scenario, a fix of the application's); the fluid
/// coupling names nothing of the application.
#[test]
fn the_engine_names_nothing_of_the_application() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let graph = module_graph(&src);
    for (m, named) in &graph {
        let layer = m.split('/').next().unwrap();
        let forbidden: &[&str] = match layer {
            "dem" => &["app", "fluid"],
            "fluid" => &["app"],
            _ => &[],
        };
        for n in named {
            let l = n.split('/').next().unwrap();
            assert!(
                !forbidden.contains(&l),
                "{m} names {n}: the layers depend one way (dem ← fluid ← app)"
            );
        }
    }
    let app_words = [
        "Tunnel",
        "Scenario",
        "ScenarioError",
        "Excavation",
        "ExcavateSpec",
        "Support",
        "SupportSpec",
        "FluidCoupling",
        "FluidSpec",
        "Calibration",
        "RadiusExpansion",
        "RunState",
        "Checkpoint",
        "seepdem::",
    ];
    let mut engine_files = 0;
    for f in rust_files(&src.join("dem")) {
        engine_files += 1;
        let code = code_of(&f);
        for w in app_words {
            let hit = code.match_indices(w).any(|(k, _)| {
                let before = code[..k]
                    .chars()
                    .next_back()
                    .is_none_or(|c| !c.is_ascii_alphanumeric() && c != '_');
                let after = code[k + w.len()..]
                    .chars()
                    .next()
                    .is_none_or(|c| !c.is_ascii_alphanumeric() && c != '_');
                before && (after || w.ends_with("::"))
            });
            assert!(!hit, "{} names `{w}`, a thing of the application", f.display());
        }
    }
    assert!(engine_files >= 8, "{engine_files} engine files read");
}

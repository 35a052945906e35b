//! The code's shape, checked (ARCHITECTURE.md): no import circles between the modules of `src/` or of
//! `coupling/src/` (a module names another by `crate::<name>`; a folder such as `src/contact/` is one module; the
//! unit tests after `#[cfg(test)]` are left out), and the fluid crate never names the DEM.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Every module of a crate's `src` folder and the modules it names.
fn module_graph(root: &Path) -> BTreeMap<String, BTreeSet<String>> {
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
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
    for f in files {
        let rel = f.strip_prefix(root).unwrap();
        let first = rel.components().next().unwrap().as_os_str().to_string_lossy();
        let module = first.trim_end_matches(".rs").to_string();
        if module == "lib" || module == "main" {
            continue;
        }
        let text = std::fs::read_to_string(&f).unwrap();
        let code = text.split("#[cfg(test)]").next().unwrap();
        let named = graph.entry(module.clone()).or_default();
        for part in code.split("crate::").skip(1) {
            let name: String = part
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() && name != module {
                named.insert(name);
            }
        }
        // `use crate::{a, b::c}`
        for part in code.split("use crate::{").skip(1) {
            let list = part.split('}').next().unwrap_or("");
            for item in list.split(',') {
                let name: String = item
                    .trim()
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() && name != module {
                    named.insert(name);
                }
            }
        }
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
    for e in std::fs::read_dir(root.join("src")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "rs") {
            let text = std::fs::read_to_string(&p).unwrap();
            assert!(!text.contains("seepdem::"), "{} names the seepdem crate", p.display());
        }
    }
}

//! `docs/architecture.md`'s crate graph is the workspace's: the same crates, each with the same
//! workspace dependencies as `cargo metadata` gives, and no cycle through them, dev
//! dependencies included.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

use pvtrack_testkit::cli::{run, succeeded};
use serde_json::Value;

/// Crate → the workspace crates it depends on.
type Graph = BTreeMap<String, BTreeSet<String>>;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The block fenced as ```` ```text crate-graph ```` in `docs/architecture.md`.
fn documented() -> Graph {
    let path = root().join("docs/architecture.md");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let block = text
        .split("```text crate-graph\n")
        .nth(1)
        .and_then(|rest| rest.split("```").next())
        .expect("docs/architecture.md has a ```text crate-graph block");
    block
        .lines()
        .filter(|line| !line.trim().is_empty())
        .map(|line| {
            let (name, deps) = line
                .split_once(':')
                .unwrap_or_else(|| panic!("not `crate: deps…`: {line:?}"));
            let deps = deps.split_whitespace().map(str::to_owned).collect();
            (name.trim().to_owned(), deps)
        })
        .collect()
}

/// `cargo metadata`'s workspace graph: normal dependencies, or with `dev` the dev ones too.
fn metadata(dev: bool) -> Graph {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut command = Command::new(cargo);
    command.current_dir(root()).args([
        "metadata",
        "--format-version",
        "1",
        "--no-deps",
        "--offline",
    ]);
    let json: Value = serde_json::from_str(&succeeded(&run(&mut command))).unwrap();
    let packages = json["packages"].as_array().unwrap();
    let names: BTreeSet<&str> = packages
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    packages
        .iter()
        .map(|p| {
            let deps = p["dependencies"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| names.contains(d["name"].as_str().unwrap()))
                .filter(|d| d["kind"].is_null() || (dev && d["kind"] == "dev"))
                .map(|d| d["name"].as_str().unwrap().to_owned())
                .collect();
            (p["name"].as_str().unwrap().to_owned(), deps)
        })
        .collect()
}

#[test]
fn the_documented_crate_graph_is_cargo_metadatas() {
    assert_eq!(
        documented(),
        metadata(false),
        "docs/architecture.md's crate graph (left) differs from cargo metadata's (right)"
    );
}

#[test]
fn no_cycle_runs_through_the_workspace_dev_dependencies_included() {
    let graph = metadata(true);
    // Depth-first: a crate met again while still on the path closes a cycle. A crate's dev
    // dependency on itself (as a test of its own binary) is not one.
    fn visit<'a>(
        graph: &'a Graph,
        name: &'a str,
        path: &mut Vec<&'a str>,
        done: &mut BTreeSet<&'a str>,
    ) {
        if done.contains(name) {
            return;
        }
        assert!(
            !path.contains(&name),
            "dependency cycle: {} -> {name}",
            path.join(" -> ")
        );
        path.push(name);
        for dep in &graph[name] {
            if dep != name {
                visit(graph, dep, path, done);
            }
        }
        path.pop();
        done.insert(name);
    }
    let mut done = BTreeSet::new();
    for name in graph.keys() {
        visit(&graph, name, &mut Vec::new(), &mut done);
    }
}

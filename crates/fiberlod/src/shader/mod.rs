//! WGSL modules and their composition, and the one GPU contract
//! ([`contract`]).
//!
//! A module names what it needs with `// #import NAME` lines. [`compose`]
//! emits each module once, every dependency before its dependents, so the
//! shaders stay ordinary `.wgsl` files beside their Rust twins. Import
//! lines are WGSL comments, so each file also reads as plain WGSL. The
//! module `contract` is not a file: [`contract::wgsl`] writes it from the
//! Rust definitions.
//!
//! Why our own composer rather than naga_oil (0.23 matches naga 30): naga_oil
//! composes into a `naga::Module` and decorates every imported name with
//! its module path, so the composed shader has no readable WGSL text.
//! fiberlod's shaders are also exported as text, to engines and to the
//! browser, with the names the documentation gives (`fiberlod_shade`,
//! `fiberlod_angles`, …); plain-text composition keeps them, and keeps the
//! `.wgsl` files valid on their own for any WGSL tool.

pub mod contract;

use std::collections::HashMap;

/// The library's shader modules, by name: the WGSL twins of
/// [`crate::bsdf`], [`crate::vmf`], [`crate::footprint`],
/// [`crate::filter`], [`crate::frame`] and [`crate::light`], each beside its Rust file, and the generated
/// `contract`.
pub fn modules() -> Vec<(&'static str, String)> {
    vec![
        ("contract", contract::wgsl()),
        ("bcsdf", include_str!("../bsdf/bcsdf.wgsl").into()),
        ("footprint", include_str!("../footprint.wgsl").into()),
        ("vmf", include_str!("../vmf.wgsl").into()),
        ("filter", include_str!("../filter/filter.wgsl").into()),
        ("frame", include_str!("../frame.wgsl").into()),
        ("light", include_str!("../light.wgsl").into()),
    ]
}

/// Why shader modules could not be composed.
#[derive(Debug, PartialEq, Eq, thiserror::Error)]
pub enum ComposeError {
    /// A module imports one that does not exist.
    #[error("shader module '{module}' (imported by '{by}') does not exist")]
    Unknown {
        /// The missing module.
        module: String,
        /// The module that imports it.
        by: String,
    },
    /// Modules import each other in a cycle.
    #[error("shader modules import each other in a cycle: {}", .0.join(" → "))]
    Cycle(Vec<String>),
}

/// The names a module imports, in order.
pub fn imports(source: &str) -> impl Iterator<Item = &str> {
    source.lines().filter_map(|l| l.trim().strip_prefix("// #import ").map(str::trim))
}

/// `entry` with all its imports, as one WGSL source.
pub fn compose(entry: &str) -> Result<String, ComposeError> {
    let m = modules();
    compose_from(&m.iter().map(|(n, s)| (*n, s.as_str())).collect::<Vec<_>>(), entry)
}

/// [`compose`] over any module table (for tests).
pub fn compose_from(modules: &[(&str, &str)], entry: &str) -> Result<String, ComposeError> {
    let table: HashMap<&str, &str> = modules.iter().copied().collect();
    let mut out = String::new();
    let mut done: Vec<&str> = Vec::new();
    let mut stack: Vec<&str> = Vec::new();
    visit(&table, entry, "(entry)", &mut stack, &mut done, &mut out)?;
    Ok(out)
}

fn visit<'a>(
    table: &HashMap<&'a str, &'a str>,
    name: &'a str,
    by: &str,
    stack: &mut Vec<&'a str>,
    done: &mut Vec<&'a str>,
    out: &mut String,
) -> Result<(), ComposeError> {
    if done.contains(&name) {
        return Ok(());
    }
    if let Some(i) = stack.iter().position(|s| *s == name) {
        let mut cycle: Vec<String> = stack[i..].iter().map(|s| s.to_string()).collect();
        cycle.push(name.to_string());
        return Err(ComposeError::Cycle(cycle));
    }
    let (&key, &src) = table
        .get_key_value(name)
        .ok_or_else(|| ComposeError::Unknown { module: name.to_string(), by: by.to_string() })?;
    stack.push(key);
    for dep in imports(src) {
        let dep: &'a str = match table.get_key_value(dep) {
            Some((k, _)) => k,
            None => return Err(ComposeError::Unknown { module: dep.to_string(), by: key.to_string() }),
        };
        visit(table, dep, key, stack, done, out)?;
    }
    stack.pop();
    out.push_str(&format!("// ---- module {key} ----\n"));
    out.push_str(src);
    out.push('\n');
    done.push(key);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn composes_each_module_once_in_dependency_order() {
        let m = [("a", "// #import b\n// #import c\nfn a() {}"), ("b", "// #import c\nfn b() {}"), ("c", "fn c() {}")];
        let s = compose_from(&m, "a").unwrap();
        let (pa, pb, pc) = (s.find("fn a").unwrap(), s.find("fn b").unwrap(), s.find("fn c").unwrap());
        assert!(pc < pb && pb < pa);
        assert_eq!(s.matches("fn c()").count(), 1);
    }

    #[test]
    fn reports_unknown_imports_and_cycles() {
        let m = [("a", "// #import zz\n"), ("x", "// #import y\n"), ("y", "// #import x\n")];
        assert_eq!(compose_from(&m, "a").unwrap_err(), ComposeError::Unknown { module: "zz".into(), by: "a".into() });
        assert_eq!(compose_from(&m, "x").unwrap_err(), ComposeError::Cycle(vec!["x".into(), "y".into(), "x".into()]));
        assert!(compose_from(&m, "nope").unwrap_err().to_string().contains("'nope'"));
    }

    /// Every composed module parses and validates with naga.
    #[test]
    fn every_module_validates() {
        for (name, _) in modules() {
            let src = compose(name).unwrap();
            let module =
                naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(&src)));
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
                .validate(&module)
                .unwrap_or_else(|e| panic!("{name}: {e:?}"));
        }
    }
}

//! Writing helpers shared by the polyMesh and field writers: the banner, the `FoamFile` header
//! and footer, label lists (ASCII and binary), patch names, and the shortest round-trip number text.

use super::lexer::Format;
use std::fmt::Write as _;

/// Shortest text that reads back to the same f64 (exponent form for very small or large values).
pub(super) fn fmt_f64(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-5..1e15).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn banner(out: &mut Vec<u8>) {
    out.extend_from_slice(
        b"/*--------------------------------*- C++ -*----------------------------------*\\\n\
          |  written by seepdem (coupling::mesh::openfoam_format) for OpenFOAM v1912    |\n\
          \\*---------------------------------------------------------------------------*/\n",
    );
}

pub(super) fn write_header(
    out: &mut Vec<u8>,
    format: Format,
    label64: bool,
    class: &str,
    location: Option<&str>,
    object: &str,
    note: Option<&str>,
) {
    banner(out);
    let mut s = String::new();
    s.push_str("FoamFile\n{\n    version     2.0;\n");
    // the entries in v1912's order: format, class, arch (binary only), note, location, object
    match format {
        Format::Ascii => s.push_str("    format      ascii;\n"),
        Format::Binary => s.push_str("    format      binary;\n"),
    }
    let _ = writeln!(s, "    class       {class};");
    if format == Format::Binary {
        let _ = writeln!(
            s,
            "    arch        \"LSB;label={};scalar=64\";",
            if label64 { 64 } else { 32 }
        );
    }
    if let Some(n) = note {
        let _ = writeln!(s, "    note        \"{n}\";");
    }
    if let Some(l) = location {
        let _ = writeln!(s, "    location    \"{l}\";");
    }
    let _ = writeln!(s, "    object      {object};");
    s.push_str("}\n// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //\n\n");
    out.extend_from_slice(s.as_bytes());
}

pub(super) fn footer(out: &mut Vec<u8>) {
    out.extend_from_slice(b"\n\n// ************************************************************************* //\n");
}

pub(super) fn write_labels(out: &mut Vec<u8>, v: &[usize], format: Format, label64: bool) {
    match format {
        Format::Ascii => {
            if v.is_empty() {
                out.extend_from_slice(b"0()\n");
                return;
            }
            let mut s = format!("{}\n(\n", v.len());
            for x in v {
                let _ = writeln!(s, "{x}");
            }
            s.push_str(")\n");
            out.extend_from_slice(s.as_bytes());
        }
        Format::Binary => {
            out.extend_from_slice(format!("\n{}\n", v.len()).as_bytes());
            if v.is_empty() {
                return;
            }
            out.push(b'(');
            for &x in v {
                if label64 {
                    out.extend_from_slice(&(x as i64).to_le_bytes());
                } else {
                    out.extend_from_slice(&(x as i32).to_le_bytes());
                }
            }
            out.push(b')');
        }
    }
}

fn needs_quotes(name: &str) -> bool {
    name.is_empty()
        || !name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_.:-<>,+".contains(&b))
}

pub(super) fn write_name(s: &mut String, name: &str) {
    if needs_quotes(name) {
        let _ = write!(s, "\"{}\"", name.replace('"', "\\\""));
    } else {
        s.push_str(name);
    }
}

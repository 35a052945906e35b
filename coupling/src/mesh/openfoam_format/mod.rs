//! OpenFOAM file formats: the polyMesh reader (and writer), and volScalarField / volVectorField
//! reading and writing, ASCII and binary, as OpenFOAM v1912 writes them
//! (`shared/reference/openfoam-v1912.md` §6).
//!
//! * [`PolyMesh::read`] reads `points`, `faces`, `owner`, `neighbour` and `boundary` (ASCII, or
//!   binary with `arch "LSB;label=32|64;scalar=32|64"`, including the compact `faceCompactList`
//!   face form that binary v1912 writes); [`PolyMesh::to_mesh_2d`] turns a one-cell-layer case
//!   with `empty` front and back patches into a [`Mesh`]. [`PolyMesh::extrude`] and
//!   [`PolyMesh::write`] go the other way, so an embedded mesh can be handed to OpenFOAM.
//! * [`VolField`] ([`VolScalarField`], [`VolVectorField`]): `uniform` / `nonuniform List<…>`
//!   internal fields and the boundary-field forms `fixedValue`, `calculated`, `zeroGradient`,
//!   `empty`, `fixedGradient` (others are kept by type name, with their `value`).
//!
//! Every malformed input gives a [`ReadError`] that names the file and the line (ASCII files) or
//! the byte offset (binary files); the readers never panic (fuzzed in `tests/readers.rs`).
//! Not supported: compressed (`.gz`) files, `#include` / `$macro` expansion, big-endian binary.

use crate::mesh::{Mesh, Vec2};
use crate::{write_atomic, CouplingError};
use std::collections::HashMap;
use std::fmt;
use std::fmt::Write as _;
use std::path::Path;

// ------------------------------------------------------------------------------------------------
// errors
// ------------------------------------------------------------------------------------------------

/// Where in a file a [`ReadError`] happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// 1-based line (ASCII files).
    Line(usize),
    /// Byte offset from the start of the file (binary files).
    Byte(usize),
    /// The file as a whole (I/O errors, cross-file consistency).
    Whole,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(l) => write!(f, ":{l}"),
            Location::Byte(b) => write!(f, " (byte {b})"),
            Location::Whole => Ok(()),
        }
    }
}

/// A malformed or unreadable mesh or field file: `file:line: message` or
/// `file (byte N): message`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}{location}: {message}")]
pub struct ReadError {
    pub file: String,
    pub location: Location,
    pub message: String,
}

impl ReadError {
    pub fn new(file: impl Into<String>, location: Location, message: impl Into<String>) -> Self {
        ReadError {
            file: file.into(),
            location,
            message: message.into(),
        }
    }
}

impl From<ReadError> for CouplingError {
    fn from(e: ReadError) -> Self {
        CouplingError::Mesh(e.to_string())
    }
}

pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>, ReadError> {
    let name = path.display().to_string();
    std::fs::read(path).map_err(|e| {
        let mut gz = path.as_os_str().to_owned();
        gz.push(".gz");
        if Path::new(&gz).exists() {
            ReadError::new(
                name.clone(),
                Location::Whole,
                "only a compressed (.gz) version exists; compressed files are not supported \
                 (gunzip it, or set `writeCompression off;`)",
            )
        } else {
            ReadError::new(name.clone(), Location::Whole, format!("cannot read: {e}"))
        }
    })
}

/// ASCII or binary (`writeFormat` in OpenFOAM's controlDict).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    #[default]
    Ascii,
    Binary,
}

/// The `FoamFile { … }` header of a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FoamHeader {
    pub format: Format,
    pub class: String,
    pub object: String,
    pub location: Option<String>,
    pub note: Option<String>,
    /// Bytes per binary label (4 or 8, from `arch`).
    pub label_bytes: usize,
    /// Bytes per binary scalar (8 or 4, from `arch`).
    pub scalar_bytes: usize,
}

impl Default for FoamHeader {
    fn default() -> Self {
        FoamHeader {
            format: Format::Ascii,
            class: String::new(),
            object: String::new(),
            location: None,
            note: None,
            label_bytes: 4,
            scalar_bytes: 8,
        }
    }
}

// ------------------------------------------------------------------------------------------------
// the tokenizer
// ------------------------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq)]
enum Tok<'a> {
    /// one of `( ) { } [ ] ;`
    P(u8),
    /// a word or number
    W(&'a str),
    /// a quoted string (without the quotes)
    S(&'a str),
}

fn show(t: Tok) -> String {
    fn cut(s: &str) -> String {
        if s.chars().count() > 40 {
            format!("{}…", s.chars().take(40).collect::<String>())
        } else {
            s.to_string()
        }
    }
    match t {
        Tok::P(c) => format!("`{}`", c as char),
        Tok::W(w) => format!("`{}`", cut(w)),
        Tok::S(s) => format!("\"{}\"", cut(s)),
    }
}

const PUNCT: &[u8] = b"(){}[];";

struct Lexer<'a> {
    data: &'a [u8],
    pos: usize,
    file: &'a str,
    binary: bool,
    label_bytes: usize,
    scalar_bytes: usize,
    /// entries that `N{value}` lists may still expand to
    uniform_budget: usize,
}

type R<T> = Result<T, ReadError>;

fn dec_label(b: &[u8]) -> i64 {
    if b.len() == 4 {
        let mut a = [0u8; 4];
        a.copy_from_slice(b);
        i32::from_le_bytes(a) as i64
    } else {
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        i64::from_le_bytes(a)
    }
}

fn dec_scalar(b: &[u8]) -> f64 {
    if b.len() == 4 {
        let mut a = [0u8; 4];
        a.copy_from_slice(b);
        f32::from_le_bytes(a) as f64
    } else {
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        f64::from_le_bytes(a)
    }
}

impl<'a> Lexer<'a> {
    fn new(data: &'a [u8], file: &'a str) -> Self {
        Lexer {
            data,
            pos: 0,
            file,
            binary: false,
            label_bytes: 4,
            scalar_bytes: 8,
            uniform_budget: 16 * data.len() + 1024,
        }
    }

    fn loc(&self, at: usize) -> Location {
        if self.binary {
            Location::Byte(at)
        } else {
            let at = at.min(self.data.len());
            Location::Line(1 + self.data[..at].iter().filter(|&&b| b == b'\n').count())
        }
    }

    fn err(&self, at: usize, msg: impl Into<String>) -> ReadError {
        ReadError::new(self.file, self.loc(at), msg)
    }

    fn skip_ws(&mut self) -> R<()> {
        let d = self.data;
        loop {
            while self.pos < d.len() && d[self.pos].is_ascii_whitespace() {
                self.pos += 1;
            }
            let rest = &d[self.pos..];
            if rest.starts_with(b"//") {
                while self.pos < d.len() && d[self.pos] != b'\n' {
                    self.pos += 1;
                }
            } else if rest.starts_with(b"/*") {
                let start = self.pos;
                match rest[2..].windows(2).position(|w| w == b"*/") {
                    Some(i) => self.pos += 2 + i + 2,
                    None => return Err(self.err(start, "unterminated /* comment")),
                }
            } else {
                return Ok(());
            }
        }
    }

    fn utf8(&self, at: usize, b: &'a [u8]) -> R<&'a str> {
        std::str::from_utf8(b).map_err(|_| self.err(at, "invalid UTF-8 in a token"))
    }

    fn next(&mut self) -> R<Option<(Tok<'a>, usize)>> {
        self.skip_ws()?;
        let d = self.data;
        if self.pos >= d.len() {
            return Ok(None);
        }
        let start = self.pos;
        let c = d[start];
        if PUNCT.contains(&c) {
            self.pos += 1;
            return Ok(Some((Tok::P(c), start)));
        }
        if c == b'"' {
            self.pos += 1;
            let s = self.pos;
            loop {
                if self.pos >= d.len() {
                    return Err(self.err(start, "unterminated string"));
                }
                match d[self.pos] {
                    b'\\' => self.pos += 2,
                    b'"' => break,
                    _ => self.pos += 1,
                }
            }
            let text = self.utf8(start, &d[s..self.pos])?;
            self.pos += 1;
            return Ok(Some((Tok::S(text), start)));
        }
        while self.pos < d.len() {
            let b = d[self.pos];
            if b.is_ascii_whitespace() || PUNCT.contains(&b) || b == b'"' {
                break;
            }
            self.pos += 1;
        }
        Ok(Some((Tok::W(self.utf8(start, &d[start..self.pos])?), start)))
    }

    fn peek(&mut self) -> R<Option<(Tok<'a>, usize)>> {
        let save = self.pos;
        let t = self.next();
        self.pos = save;
        t
    }

    /// Position of the next token (after whitespace and comments).
    fn here(&mut self) -> R<usize> {
        self.skip_ws()?;
        Ok(self.pos)
    }

    fn tok(&mut self, what: &str) -> R<(Tok<'a>, usize)> {
        match self.next()? {
            Some(t) => Ok(t),
            None => Err(self.err(self.data.len(), format!("unexpected end of file, expected {what}"))),
        }
    }

    fn punct(&mut self, c: u8) -> R<usize> {
        let want = format!("`{}`", c as char);
        let (t, at) = self.tok(&want)?;
        if t == Tok::P(c) {
            Ok(at)
        } else {
            Err(self.err(at, format!("expected {want}, found {}", show(t))))
        }
    }

    /// A word or a quoted string.
    fn word(&mut self, what: &str) -> R<(&'a str, usize)> {
        let (t, at) = self.tok(what)?;
        match t {
            Tok::W(w) | Tok::S(w) => Ok((w, at)),
            _ => Err(self.err(at, format!("expected {what}, found {}", show(t)))),
        }
    }

    /// A word parsed as `T` (`what` names it in the error).
    fn parsed<T: std::str::FromStr>(&mut self, what: &str) -> R<T> {
        let (t, at) = self.tok(what)?;
        match t {
            Tok::W(w) => w.parse::<T>().ok(),
            _ => None,
        }
        .ok_or_else(|| self.err(at, format!("expected {what}, found {}", show(t))))
    }

    fn label(&mut self) -> R<i64> {
        self.parsed("an integer")
    }

    fn scalar(&mut self) -> R<f64> {
        self.parsed("a number")
    }

    fn expect_end(&mut self) -> R<()> {
        match self.next()? {
            None => Ok(()),
            Some((t, at)) => Err(self.err(at, format!("unexpected {} after the data", show(t)))),
        }
    }

    /// `( raw bytes )` of a binary list.
    fn raw(&mut self, n_bytes: usize) -> R<(&'a [u8], usize)> {
        self.punct(b'(')?;
        let start = self.pos;
        let end = match start.checked_add(n_bytes) {
            Some(e) if e < self.data.len() => e,
            _ => {
                return Err(self.err(
                    start,
                    format!("binary block of {n_bytes} bytes runs past the end of the file"),
                ))
            }
        };
        if self.data[end] != b')' {
            return Err(self.err(end, "expected `)` after the binary block (wrong size or arch?)"));
        }
        self.pos = end + 1;
        Ok((&self.data[start..end], start))
    }

    /// A list in any of OpenFOAM's forms: `N(…)`, `N{v}`, `(…)`, or in binary files `N(raw)` and a
    /// bare `0`. `check(i, &x)` validates each entry; its message is placed at the entry.
    #[allow(clippy::too_many_arguments)]
    fn list<T: Clone>(
        &mut self,
        what: &str,
        contiguous: bool,
        raw_size: usize,
        mut ascii: impl FnMut(&mut Self) -> R<T>,
        raw: impl Fn(&[u8]) -> T,
        mut check: impl FnMut(usize, &T) -> Result<(), String>,
    ) -> R<Vec<T>> {
        let (t, at) = self.tok(what)?;
        let n = match t {
            Tok::W(w) => match w.parse::<u64>().ok().and_then(|n| usize::try_from(n).ok()) {
                Some(n) => n,
                None => return Err(self.err(at, format!("expected the size of {what}, found {}", show(t)))),
            },
            Tok::P(b'(') if !(self.binary && contiguous) => {
                let mut v = Vec::new();
                loop {
                    let p = self.here()?;
                    match self.peek()? {
                        Some((Tok::P(b')'), _)) => {
                            self.next()?;
                            return Ok(v);
                        }
                        None => return Err(self.err(p, format!("unexpected end of file in {what}"))),
                        _ => {
                            let x = ascii(self)?;
                            check(v.len(), &x).map_err(|m| self.err(p, m))?;
                            v.push(x);
                        }
                    }
                }
            }
            _ => return Err(self.err(at, format!("expected {what}, found {}", show(t)))),
        };
        if self.binary && contiguous {
            if n == 0 {
                // v1912 writes an empty binary list as a bare `0`; accept `0()` as well
                if let Some((Tok::P(b'('), _)) = self.peek()? {
                    self.punct(b'(')?;
                    self.punct(b')')?;
                }
                return Ok(Vec::new());
            }
            let bytes = n
                .checked_mul(raw_size)
                .ok_or_else(|| self.err(at, format!("size {n} of {what} is too large")))?;
            let (blob, start) = self.raw(bytes)?;
            let mut v = Vec::with_capacity(n);
            for (i, chunk) in blob.chunks_exact(raw_size).enumerate() {
                let x = raw(chunk);
                check(i, &x).map_err(|m| self.err(start + i * raw_size, m))?;
                v.push(x);
            }
            return Ok(v);
        }
        let (t, at2) = self.tok("`(` or `{`")?;
        match t {
            Tok::P(b'(') => {
                let mut v = Vec::with_capacity(n.min(self.data.len() - self.pos));
                for i in 0..n {
                    let p = self.here()?;
                    let x = ascii(self)?;
                    check(i, &x).map_err(|m| self.err(p, m))?;
                    v.push(x);
                }
                let p = self.here()?;
                match self.tok("`)`")? {
                    (Tok::P(b')'), _) => Ok(v),
                    (t, _) => Err(self.err(
                        p,
                        format!("expected `)` after the {n} entries of {what}, found {}", show(t)),
                    )),
                }
            }
            Tok::P(b'{') if contiguous => {
                // `N{value}` (OpenFOAM writes it for plain values only): the expansions of one file
                // together may not exceed 16 entries per byte, so a tiny file cannot ask for gigabytes
                if n > self.uniform_budget {
                    return Err(self.err(at, format!("uniform list size {n} is implausibly large for this file")));
                }
                self.uniform_budget -= n;
                let p = self.here()?;
                let x = ascii(self)?;
                check(0, &x).map_err(|m| self.err(p, m))?;
                self.punct(b'}')?;
                Ok(vec![x; n])
            }
            _ => Err(self.err(
                at2,
                format!("expected `(` or `{{` after the size of {what}, found {}", show(t)),
            )),
        }
    }

    fn labels(&mut self, what: &str, check: impl FnMut(usize, &i64) -> Result<(), String>) -> R<Vec<i64>> {
        let lb = self.label_bytes;
        self.list(what, true, lb, |lx| lx.label(), dec_label, check)
    }

    fn vectors(&mut self, what: &str, check: impl FnMut(usize, &[f64; 3]) -> Result<(), String>) -> R<Vec<[f64; 3]>> {
        let sb = self.scalar_bytes;
        self.list(
            what,
            true,
            3 * sb,
            |lx| {
                lx.punct(b'(')?;
                let v = [lx.scalar()?, lx.scalar()?, lx.scalar()?];
                lx.punct(b')')?;
                Ok(v)
            },
            move |b| {
                [
                    dec_scalar(&b[..sb]),
                    dec_scalar(&b[sb..2 * sb]),
                    dec_scalar(&b[2 * sb..]),
                ]
            },
            check,
        )
    }

    fn value<T: FieldValue>(&mut self) -> R<T> {
        let mut c = [0.0; 9];
        if T::N == 1 {
            c[0] = self.scalar()?;
        } else {
            self.punct(b'(')?;
            for x in c.iter_mut().take(T::N) {
                *x = self.scalar()?;
            }
            self.punct(b')')?;
        }
        Ok(T::from_components(&c[..T::N]))
    }

    fn values<T: FieldValue>(&mut self, what: &str) -> R<Vec<T>> {
        let sb = self.scalar_bytes;
        self.list(
            what,
            true,
            T::N * sb,
            |lx| lx.value::<T>(),
            move |b| {
                let mut c = [0.0; 9];
                for (i, x) in c.iter_mut().take(T::N).enumerate() {
                    *x = dec_scalar(&b[i * sb..(i + 1) * sb]);
                }
                T::from_components(&c[..T::N])
            },
            |_, _| Ok(()),
        )
    }

    /// Skip the value of an unknown entry: a `{ … }` dictionary, or tokens up to `;`.
    fn skip_value(&mut self) -> R<()> {
        let mut depth = 0usize;
        let mut first = true;
        loop {
            let (t, at) = self.tok("`;`")?;
            match t {
                Tok::P(b'{') if first => return self.skip_block(),
                Tok::P(b';') if depth == 0 => return Ok(()),
                Tok::P(b'(' | b'{' | b'[') => depth += 1,
                Tok::P(b')' | b'}' | b']') => {
                    if depth == 0 {
                        return Err(self.err(at, format!("unbalanced {}", show(t))));
                    }
                    depth -= 1;
                }
                Tok::W(w) if self.binary && w.starts_with("List<") => self.skip_binary_list(w, at)?,
                _ => {}
            }
            first = false;
        }
    }

    /// After a `{`: skip to the matching `}`.
    fn skip_block(&mut self) -> R<()> {
        let mut depth = 1usize;
        loop {
            let (t, at) = self.tok("`}`")?;
            match t {
                Tok::P(b'(' | b'{' | b'[') => depth += 1,
                Tok::P(b')' | b'}' | b']') => {
                    depth -= 1;
                    if depth == 0 {
                        return if t == Tok::P(b'}') {
                            Ok(())
                        } else {
                            Err(self.err(at, format!("unbalanced {}", show(t))))
                        };
                    }
                }
                Tok::W(w) if self.binary && w.starts_with("List<") => self.skip_binary_list(w, at)?,
                _ => {}
            }
        }
    }

    fn skip_binary_list(&mut self, tag: &str, at: usize) -> R<()> {
        let (n, elem) = match tag {
            "List<scalar>" | "List<sphericalTensor>" => (1, self.scalar_bytes),
            "List<vector>" => (3, self.scalar_bytes),
            "List<symmTensor>" => (6, self.scalar_bytes),
            "List<tensor>" => (9, self.scalar_bytes),
            "List<label>" => (1, self.label_bytes),
            _ => return Err(self.err(at, format!("cannot read a binary `{tag}`"))),
        };
        self.list(tag, true, n * elem, |_| Ok(()), |_| (), |_, _| Ok(()))?;
        Ok(())
    }

    /// The optional `FoamFile { … }` header; switches the lexer to binary if it says so.
    fn header(&mut self) -> R<FoamHeader> {
        let mut h = FoamHeader::default();
        match self.peek()? {
            Some((Tok::W("FoamFile"), _)) => {
                self.next()?;
            }
            _ => return Ok(h),
        }
        self.punct(b'{')?;
        let mut arch: Option<(String, usize)> = None;
        loop {
            let (t, at) = self.tok("a FoamFile entry or `}`")?;
            let key = match t {
                Tok::P(b'}') => break,
                Tok::W(k) => k,
                _ => return Err(self.err(at, format!("expected a FoamFile entry, found {}", show(t)))),
            };
            let (val, vat) = match self.peek()? {
                Some((Tok::W(v) | Tok::S(v), vat)) => {
                    self.next()?;
                    (v.to_string(), vat)
                }
                _ => {
                    self.skip_value()?;
                    continue;
                }
            };
            self.punct(b';')?;
            match key {
                "format" => {
                    h.format = match val.as_str() {
                        "ascii" => Format::Ascii,
                        "binary" => Format::Binary,
                        _ => return Err(self.err(vat, format!("unknown format `{val}`"))),
                    }
                }
                "class" => h.class = val,
                "object" => h.object = val,
                "location" => h.location = Some(val),
                "note" => h.note = Some(val),
                "arch" => arch = Some((val, vat)),
                _ => {}
            }
        }
        if let Some((a, at)) = arch {
            for part in a.split(';').map(str::trim).filter(|p| !p.is_empty()) {
                match part {
                    "LSB" => {}
                    "MSB" => return Err(self.err(at, "big-endian (MSB) binary files are not supported")),
                    "label=32" => h.label_bytes = 4,
                    "label=64" => h.label_bytes = 8,
                    "scalar=64" => h.scalar_bytes = 8,
                    "scalar=32" => h.scalar_bytes = 4,
                    _ if part.starts_with("label=") || part.starts_with("scalar=") => {
                        return Err(self.err(at, format!("unsupported arch entry `{part}`")))
                    }
                    _ => {}
                }
            }
        }
        self.binary = h.format == Format::Binary;
        self.label_bytes = h.label_bytes;
        self.scalar_bytes = h.scalar_bytes;
        Ok(h)
    }
}

// ------------------------------------------------------------------------------------------------
// writing helpers
// ------------------------------------------------------------------------------------------------

/// Shortest text that reads back to the same f64 (exponent form for very small or large values).
pub(crate) fn fmt_f64(x: f64) -> String {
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
          |  written by seepdem (coupling::foam) in the format of OpenFOAM v1912        |\n\
          \\*---------------------------------------------------------------------------*/\n",
    );
}

fn write_header(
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

fn footer(out: &mut Vec<u8>) {
    out.extend_from_slice(b"\n\n// ************************************************************************* //\n");
}

fn write_labels(out: &mut Vec<u8>, v: &[usize], format: Format, label64: bool) {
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

fn write_name(s: &mut String, name: &str) {
    if needs_quotes(name) {
        let _ = write!(s, "\"{}\"", name.replace('"', "\\\""));
    } else {
        s.push_str(name);
    }
}

// ------------------------------------------------------------------------------------------------
// polyMesh
// ------------------------------------------------------------------------------------------------

/// One entry of `constant/polyMesh/boundary`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PolyPatch {
    pub name: String,
    /// `type`: `patch`, `wall`, `empty`, `symmetryPlane`, …
    pub kind: String,
    pub n_faces: usize,
    pub start_face: usize,
    pub in_groups: Vec<String>,
}

/// A 3D OpenFOAM polyMesh as stored in `constant/polyMesh`.
#[derive(Debug, Clone, PartialEq)]
pub struct PolyMesh {
    pub points: Vec<[f64; 3]>,
    /// Point labels of each face, ordered so that the normal points from owner to neighbour.
    pub faces: Vec<Vec<usize>>,
    pub owner: Vec<usize>,
    /// One entry per internal face.
    pub neighbour: Vec<usize>,
    pub patches: Vec<PolyPatch>,
    pub n_cells: usize,
    /// The directory (or label) it was read from, for error messages.
    pub source: String,
}

/// The five polyMesh files as bytes (for reading from memory, or writing).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct PolyMeshFiles {
    pub points: Vec<u8>,
    pub faces: Vec<u8>,
    pub owner: Vec<u8>,
    pub neighbour: Vec<u8>,
    pub boundary: Vec<u8>,
}

fn parse_points(data: &[u8], file: &str) -> R<Vec<[f64; 3]>> {
    let mut lx = Lexer::new(data, file);
    lx.header()?;
    let p = lx.vectors("the point list", |i, v| {
        if v.iter().all(|c| c.is_finite()) {
            Ok(())
        } else {
            Err(format!("point {i} is not finite: {v:?}"))
        }
    })?;
    lx.expect_end()?;
    Ok(p)
}

fn to_index(v: i64, n: usize, what: &str) -> Result<usize, String> {
    if v >= 0 && (v as u64) < n as u64 {
        Ok(v as usize)
    } else {
        Err(format!("{what} {v} out of range 0..{n}"))
    }
}

fn parse_faces(data: &[u8], file: &str, n_points: usize) -> R<Vec<Vec<usize>>> {
    let mut lx = Lexer::new(data, file);
    let h = lx.header()?;
    let point_check = |_: usize, v: &i64| to_index(*v, n_points, "point label").map(|_| ());
    let faces = if h.class == "faceCompactList" {
        let mut prev = 0i64;
        let offsets = lx.labels("the face offsets", |i, &v| {
            if i == 0 && v != 0 {
                return Err(format!("the first face offset must be 0, found {v}"));
            }
            if i > 0 && v.checked_sub(prev).is_none_or(|d| d < 3) {
                return Err(format!("face {} has fewer than 3 points (offset {prev} to {v})", i - 1));
            }
            prev = v;
            Ok(())
        })?;
        let at = lx.here()?;
        let elems = lx.labels("the face point labels", point_check)?;
        let last = offsets.last().copied().unwrap_or(0);
        if offsets.is_empty() || last != elems.len() as i64 {
            return Err(lx.err(
                at,
                format!(
                    "the last face offset ({last}) does not match the {} point labels",
                    elems.len()
                ),
            ));
        }
        offsets
            .windows(2)
            .map(|w| {
                elems[w[0] as usize..w[1] as usize]
                    .iter()
                    .map(|&p| p as usize)
                    .collect()
            })
            .collect()
    } else {
        lx.list(
            "the face list",
            false,
            0,
            |lx| {
                let f = lx.labels("a face", point_check)?;
                Ok(f.into_iter().map(|p| p as usize).collect::<Vec<usize>>())
            },
            |_| Vec::new(),
            |i, f: &Vec<usize>| {
                if f.len() < 3 {
                    Err(format!("face {i} has {} points (at least 3 needed)", f.len()))
                } else {
                    Ok(())
                }
            },
        )?
    };
    lx.expect_end()?;
    Ok(faces)
}

fn parse_owner(data: &[u8], file: &str, n_faces: usize) -> R<Vec<usize>> {
    let mut lx = Lexer::new(data, file);
    lx.header()?;
    let at = lx.here()?;
    let o = lx.labels("the owner list", |i, &v| {
        if i >= n_faces {
            return Err(format!("more owner entries than the {n_faces} faces"));
        }
        // a cell label is below the number of faces (every cell owns at least one)
        to_index(v, n_faces, "owner (cell label)").map(|_| ())
    })?;
    if o.len() != n_faces {
        return Err(lx.err(at, format!("{} owner entries for {n_faces} faces", o.len())));
    }
    lx.expect_end()?;
    Ok(o.into_iter().map(|v| v as usize).collect())
}

fn parse_neighbour(data: &[u8], file: &str, owner: &[usize]) -> R<Vec<usize>> {
    let mut lx = Lexer::new(data, file);
    lx.header()?;
    let mut ended = false;
    let n = lx.labels("the neighbour list", |i, &v| {
        if i >= owner.len() {
            return Err(format!("more neighbour entries than the {} faces", owner.len()));
        }
        // some writers pad the list with -1 for the boundary faces
        if v == -1 {
            ended = true;
            return Ok(());
        }
        if ended {
            return Err(format!("neighbour {v} after a -1 entry"));
        }
        let c = to_index(v, owner.len(), "neighbour (cell label)")?;
        if c == owner[i] {
            return Err(format!("face {i}: neighbour equals owner ({c})"));
        }
        Ok(())
    })?;
    lx.expect_end()?;
    Ok(n.into_iter().take_while(|&v| v >= 0).map(|v| v as usize).collect())
}

fn parse_boundary(data: &[u8], file: &str, n_faces: usize, n_internal: usize) -> R<Vec<PolyPatch>> {
    let mut lx = Lexer::new(data, file);
    lx.header()?;
    let patch = |lx: &mut Lexer| -> R<(PolyPatch, usize)> {
        let (name, at) = lx.word("a patch name")?;
        lx.punct(b'{')?;
        let mut p = PolyPatch {
            name: name.to_string(),
            kind: String::new(),
            n_faces: usize::MAX,
            start_face: usize::MAX,
            in_groups: Vec::new(),
        };
        loop {
            let (t, kat) = lx.tok("a patch entry or `}`")?;
            let key = match t {
                Tok::P(b'}') => break,
                Tok::W(k) => k,
                _ => return Err(lx.err(kat, format!("expected a patch entry, found {}", show(t)))),
            };
            if key.starts_with('#') || key.starts_with('$') {
                return Err(lx.err(kat, format!("`{key}`: directives and macros are not supported")));
            }
            match key {
                "type" => {
                    p.kind = lx.word("the patch type")?.0.to_string();
                    lx.punct(b';')?;
                }
                "nFaces" | "startFace" => {
                    let vat = lx.here()?;
                    let v = lx.label()?;
                    let v = usize::try_from(v).map_err(|_| lx.err(vat, format!("{key} must be >= 0, found {v}")))?;
                    if key == "nFaces" {
                        p.n_faces = v;
                    } else {
                        p.start_face = v;
                    }
                    lx.punct(b';')?;
                }
                "inGroups" => {
                    if let Some((Tok::W(w), _)) = lx.peek()? {
                        if w.starts_with("List<") {
                            lx.next()?;
                        }
                    }
                    p.in_groups = lx.list(
                        "the group list",
                        false,
                        0,
                        |lx| lx.word("a group name").map(|(w, _)| w.to_string()),
                        |_| String::new(),
                        |_, _| Ok(()),
                    )?;
                    lx.punct(b';')?;
                }
                _ => lx.skip_value()?,
            }
        }
        if p.kind.is_empty() || p.n_faces == usize::MAX || p.start_face == usize::MAX {
            return Err(lx.err(at, format!("patch `{}` lacks type, nFaces or startFace", p.name)));
        }
        Ok((p, at))
    };
    let entries = lx.list(
        "the patch list",
        false,
        0,
        patch,
        |_| (PolyPatch::default_empty(), 0),
        |_, _| Ok(()),
    )?;
    lx.expect_end()?;
    let mut next = n_internal;
    for (p, at) in &entries {
        if p.start_face != next {
            return Err(lx.err(
                *at,
                format!(
                    "patch `{}` starts at face {} but face {next} is expected",
                    p.name, p.start_face
                ),
            ));
        }
        next = p.start_face.saturating_add(p.n_faces);
        if next > n_faces {
            return Err(lx.err(*at, format!("patch `{}` runs past the {n_faces} faces", p.name)));
        }
    }
    if next != n_faces {
        return Err(lx.err(
            data.len(),
            format!("the patches cover faces {n_internal}..{next}, not all boundary faces up to {n_faces}"),
        ));
    }
    Ok(entries.into_iter().map(|(p, _)| p).collect())
}

impl PolyPatch {
    fn default_empty() -> Self {
        PolyPatch {
            name: String::new(),
            kind: String::new(),
            n_faces: 0,
            start_face: 0,
            in_groups: Vec::new(),
        }
    }

    pub fn faces(&self) -> std::ops::Range<usize> {
        self.start_face..self.start_face + self.n_faces
    }
}

/// Newell normal (area vector) of a polygon.
fn newell(pts: &[[f64; 3]], face: &[usize]) -> [f64; 3] {
    let mut n = [0.0; 3];
    for i in 0..face.len() {
        let p = pts[face[i]];
        let q = pts[face[(i + 1) % face.len()]];
        n[0] += (p[1] - q[1]) * (p[2] + q[2]);
        n[1] += (p[2] - q[2]) * (p[0] + q[0]);
        n[2] += (p[0] - q[0]) * (p[1] + q[1]);
    }
    [n[0] * 0.5, n[1] * 0.5, n[2] * 0.5]
}

impl PolyMesh {
    /// Read `dir` = a `constant/polyMesh` directory.
    pub fn read(dir: &Path) -> Result<PolyMesh, ReadError> {
        let f = |n: &str| read_file(&dir.join(n));
        let files = PolyMeshFiles {
            points: f("points")?,
            faces: f("faces")?,
            owner: f("owner")?,
            neighbour: f("neighbour")?,
            boundary: f("boundary")?,
        };
        PolyMesh::parse(&dir.display().to_string(), &files)
    }

    /// Read `case/constant/polyMesh`.
    pub fn read_case(case: &Path) -> Result<PolyMesh, ReadError> {
        PolyMesh::read(&case.join("constant").join("polyMesh"))
    }

    /// Parse the five files from memory; `dir` labels them in error messages (`dir/points`, …).
    pub fn parse(dir: &str, files: &PolyMeshFiles) -> Result<PolyMesh, ReadError> {
        let name = |n: &str| format!("{dir}/{n}");
        let points = parse_points(&files.points, &name("points"))?;
        let faces = parse_faces(&files.faces, &name("faces"), points.len())?;
        let owner = parse_owner(&files.owner, &name("owner"), faces.len())?;
        let neighbour = parse_neighbour(&files.neighbour, &name("neighbour"), &owner)?;
        let patches = parse_boundary(&files.boundary, &name("boundary"), faces.len(), neighbour.len())?;
        let n_cells = owner.iter().chain(&neighbour).map(|&c| c + 1).max().unwrap_or(0);
        let mut used = vec![false; n_cells];
        for &c in owner.iter().chain(&neighbour) {
            used[c] = true;
        }
        if let Some(c) = used.iter().position(|u| !u) {
            return Err(ReadError::new(
                name("owner"),
                Location::Whole,
                format!("cell {c} has no faces (the cell labels run to {})", n_cells - 1),
            ));
        }
        Ok(PolyMesh {
            points,
            faces,
            owner,
            neighbour,
            patches,
            n_cells,
            source: dir.to_string(),
        })
    }

    pub fn n_internal_faces(&self) -> usize {
        self.neighbour.len()
    }

    pub fn patch(&self, name: &str) -> Option<&PolyPatch> {
        self.patches.iter().find(|p| p.name == name)
    }

    fn err(&self, msg: impl Into<String>) -> ReadError {
        ReadError::new(self.source.clone(), Location::Whole, msg)
    }

    /// The checks the file readers make, for a `PolyMesh` built or edited in code.
    fn check_consistent(&self) -> Result<(), ReadError> {
        let nf = self.faces.len();
        if self.owner.len() != nf || self.neighbour.len() > nf {
            return Err(self.err(format!(
                "{} faces, {} owners, {} neighbours",
                nf,
                self.owner.len(),
                self.neighbour.len()
            )));
        }
        if let Some(f) = self
            .faces
            .iter()
            .position(|f| f.len() < 3 || f.iter().any(|&p| p >= self.points.len()))
        {
            return Err(self.err(format!("face {f}: fewer than 3 points or a point label out of range")));
        }
        if self.n_cells > nf || self.owner.iter().chain(&self.neighbour).any(|&c| c >= self.n_cells) {
            return Err(self.err(format!("an owner or neighbour is not below n_cells = {}", self.n_cells)));
        }
        let mut next = self.n_internal_faces();
        for p in &self.patches {
            if p.start_face != next || p.n_faces > nf - next {
                return Err(self.err(format!(
                    "patch `{}` does not continue the face order at face {next}",
                    p.name
                )));
            }
            next += p.n_faces;
        }
        if next != nf {
            return Err(self.err(format!("the patches end at face {next}, the mesh has {nf}")));
        }
        Ok(())
    }

    /// The 2D mesh of a one-cell-layer case: see [`PolyMesh::to_mesh_2d_with_map`].
    pub fn to_mesh_2d(&self) -> Result<Mesh, ReadError> {
        self.to_mesh_2d_with_map().map(|(m, _)| m)
    }

    /// Turn a 2D case (one cell layer between two planes normal to a coordinate axis, the front
    /// and back faces in `empty` patches) into a [`Mesh`]:
    ///
    /// * cell `c` of the [`Mesh`] is cell `c` of the polyMesh, its polygon the cell's face on the
    ///   front plane (the one further along the axis), in plane coordinates (x, y) for a z
    ///   normal, (x, z) for a y normal, (y, z) for an x normal;
    /// * the empty patches are dropped, the others kept by name and in order (also when empty);
    /// * the thickness is the distance between the two planes.
    ///
    /// The second result maps each [`Mesh`] face to its polyMesh face. The topology is checked
    /// against the polyMesh (every side face found, internal/boundary status, owner and
    /// neighbour, patch), so a mesh that is not a one-layer extrusion is an error.
    pub fn to_mesh_2d_with_map(&self) -> Result<(Mesh, Vec<usize>), ReadError> {
        self.check_consistent()?;
        if let Some(p) = self.patches.iter().find(|p| p.kind == "wedge") {
            return Err(self.err(format!(
                "patch `{}` is a wedge: axisymmetric cases are not supported",
                p.name
            )));
        }
        let n_faces = self.faces.len();
        let mut face_patch = vec![usize::MAX; n_faces];
        for (i, p) in self.patches.iter().enumerate() {
            for f in p.faces() {
                face_patch[f] = i;
            }
        }
        let is_empty = |f: usize| face_patch[f] != usize::MAX && self.patches[face_patch[f]].kind == "empty";
        let empties: Vec<usize> = (0..n_faces).filter(|&f| is_empty(f)).collect();
        if empties.is_empty() {
            return Err(self.err("no `empty` patch: not a 2D (one cell layer) case"));
        }
        // the axis of the empty planes
        let n0 = newell(&self.points, &self.faces[empties[0]]);
        let axis = (0..3).max_by(|&a, &b| n0[a].abs().total_cmp(&n0[b].abs())).unwrap_or(2);
        let mut s_min = f64::INFINITY;
        let mut s_max = f64::NEG_INFINITY;
        for &f in &empties {
            let n = newell(&self.points, &self.faces[f]);
            let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if norm.is_nan() || norm <= 0.0 || (0..3).any(|k| k != axis && n[k].abs() > 1e-6 * norm) {
                return Err(self.err(format!(
                    "empty face {f} is not normal to the {} axis (normal {n:?}); the empty planes must be \
                     normal to a coordinate axis",
                    ["x", "y", "z"][axis]
                )));
            }
            for &p in &self.faces[f] {
                s_min = s_min.min(self.points[p][axis]);
                s_max = s_max.max(self.points[p][axis]);
            }
        }
        let thickness = s_max - s_min;
        if !(thickness > 0.0 && thickness.is_finite()) {
            return Err(self.err("the empty faces all lie in one plane: zero thickness"));
        }
        let tol = 1e-6 * thickness;
        let on = |p: usize, s: f64| (self.points[p][axis] - s).abs() <= tol;
        // front / back face of each cell
        let mut front = vec![usize::MAX; self.n_cells];
        let mut back = vec![usize::MAX; self.n_cells];
        for &f in &empties {
            let c = self.owner[f];
            let slot = if self.faces[f].iter().all(|&p| on(p, s_max)) {
                &mut front[c]
            } else if self.faces[f].iter().all(|&p| on(p, s_min)) {
                &mut back[c]
            } else {
                return Err(self.err(format!("empty face {f} lies on neither of the two planes")));
            };
            if *slot != usize::MAX {
                return Err(self.err(format!(
                    "cell {c} has two empty faces on the same plane: not one cell layer"
                )));
            }
            *slot = f;
        }
        if let Some(c) = (0..self.n_cells).find(|&c| front[c] == usize::MAX || back[c] == usize::MAX) {
            return Err(self.err(format!("cell {c} lacks a front or back empty face: not one cell layer")));
        }
        // plane points, numbered in the polyMesh's order
        let (i0, i1) = match axis {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let mut map = vec![usize::MAX; self.points.len()];
        for &f in &front {
            for &p in &self.faces[f] {
                map[p] = 0;
            }
        }
        let mut points2 = Vec::new();
        for (p, m) in map.iter_mut().enumerate() {
            if *m == 0 {
                *m = points2.len();
                points2.push(Vec2::new(self.points[p][i0], self.points[p][i1]));
            }
        }
        let cells: Vec<Vec<usize>> = front
            .iter()
            .map(|&f| self.faces[f].iter().map(|&p| map[p]).collect())
            .collect();
        // side faces: their edge on the front plane
        let kept: Vec<usize> = (0..self.patches.len())
            .filter(|&i| self.patches[i].kind != "empty")
            .collect();
        let mut kept_index = vec![usize::MAX; self.patches.len()];
        for (k, &i) in kept.iter().enumerate() {
            kept_index[i] = k;
        }
        let mut side: HashMap<(usize, usize), usize> = HashMap::new();
        let mut classes: HashMap<[u64; 4], usize> = HashMap::new();
        for f in (0..n_faces).filter(|&f| !is_empty(f)) {
            let fp: Vec<usize> = self.faces[f].iter().copied().filter(|&p| on(p, s_max)).collect();
            if fp.len() != 2 || fp.iter().any(|&p| map[p] == usize::MAX) {
                return Err(self.err(format!(
                    "face {f} has {} points on the front plane (2 expected for a side face of a one-layer mesh)",
                    fp.len()
                )));
            }
            let (a, b) = (map[fp[0]].min(map[fp[1]]), map[fp[0]].max(map[fp[1]]));
            if side.insert((a, b), f).is_some() {
                return Err(self.err(format!("two faces share the front-plane edge of face {f}")));
            }
            if f >= self.n_internal_faces() {
                let k = kept_index[face_patch[f]];
                let key = edge_key(points2[a], points2[b]);
                if let Some(old) = classes.insert(key, k) {
                    if old != k {
                        return Err(self.err(format!("face {f}: two boundary faces at the same place")));
                    }
                }
            }
        }
        let names: Vec<&str> = kept.iter().map(|&i| self.patches[i].name.as_str()).collect();
        let mesh = Mesh::from_polygons(points2, cells, &names, thickness, |p, q| {
            classes.get(&edge_key(p, q)).copied()
        })
        .map_err(|e| self.err(e.to_string()))?;
        let mut face_map = Vec::with_capacity(mesh.n_faces());
        for (i, mf) in mesh.faces.iter().enumerate() {
            let [a, b] = mf.vertices;
            let pf = *side
                .get(&(a.min(b), a.max(b)))
                .ok_or_else(|| self.err(format!("2D face {i} has no polyMesh face")))?;
            let ok = match mf.neighbour {
                Some(n) => {
                    pf < self.n_internal_faces() && {
                        let (o2, n2) = (self.owner[pf], self.neighbour[pf]);
                        (o2 == mf.owner && n2 == n) || (o2 == n && n2 == mf.owner)
                    }
                }
                None => {
                    pf >= self.n_internal_faces()
                        && self.owner[pf] == mf.owner
                        && mf.patch == Some(kept_index[face_patch[pf]])
                }
            };
            if !ok {
                return Err(self.err(format!(
                    "2D face {i} and polyMesh face {pf} disagree on owner, neighbour or patch"
                )));
            }
            face_map.push(pf);
        }
        if mesh.n_faces() != side.len() {
            return Err(self.err(format!(
                "{} side faces in the polyMesh but {} faces in the 2D mesh",
                side.len(),
                mesh.n_faces()
            )));
        }
        Ok((mesh, face_map))
    }

    /// One cell layer from a 2D mesh: back plane at `z0`, front plane at `z0 + mesh.thickness`,
    /// the mesh's patches (type `patch`) in order and then an `empty` patch `empty_patch` with the
    /// back faces and then the front faces. Face `f < mesh.n_faces()` of the result is face `f` of
    /// the mesh; cell `c` is cell `c`.
    pub fn extrude(mesh: &Mesh, z0: f64, empty_patch: &str) -> PolyMesh {
        let n = mesh.points.len();
        let z1 = z0 + mesh.thickness;
        let mut points: Vec<[f64; 3]> = mesh.points.iter().map(|p| [p.x, p.y, z0]).collect();
        points.extend(mesh.points.iter().map(|p| [p.x, p.y, z1]));
        let mut faces = Vec::new();
        let mut owner = Vec::new();
        let mut neighbour = Vec::new();
        for f in &mesh.faces {
            let [a, b] = f.vertices;
            // (a, b) is in the owner's counter-clockwise order: this quad's normal is the 2D one
            faces.push(vec![a, b, b + n, a + n]);
            owner.push(f.owner);
            if let Some(nb) = f.neighbour {
                neighbour.push(nb);
            }
        }
        for (c, l) in mesh.cell_vertices.iter().enumerate() {
            faces.push(l.iter().rev().copied().collect());
            owner.push(c);
        }
        for (c, l) in mesh.cell_vertices.iter().enumerate() {
            faces.push(l.iter().map(|&v| v + n).collect());
            owner.push(c);
        }
        let mut patches: Vec<PolyPatch> = mesh
            .patches
            .iter()
            .map(|p| PolyPatch {
                name: p.name.clone(),
                kind: "patch".into(),
                n_faces: p.size,
                start_face: p.start,
                in_groups: Vec::new(),
            })
            .collect();
        patches.push(PolyPatch {
            name: empty_patch.to_string(),
            kind: "empty".into(),
            n_faces: 2 * mesh.n_cells(),
            start_face: mesh.n_faces(),
            in_groups: vec!["empty".into()],
        });
        PolyMesh {
            points,
            faces,
            owner,
            neighbour,
            patches,
            n_cells: mesh.n_cells(),
            source: "(extruded)".into(),
        }
    }

    /// The five files in `format` (binary: `faceCompactList` faces, as v1912 writes them).
    pub fn to_files(&self, format: Format) -> PolyMeshFiles {
        let max_label = self
            .faces
            .iter()
            .map(|f| f.len())
            .sum::<usize>()
            .max(self.points.len())
            .max(self.n_cells);
        let l64 = max_label > i32::MAX as usize;
        let note = format!(
            "nPoints:{}  nCells:{}  nFaces:{}  nInternalFaces:{}",
            self.points.len(),
            self.n_cells,
            self.faces.len(),
            self.neighbour.len()
        );
        let mut files = PolyMeshFiles::default();
        // points
        let out = &mut files.points;
        write_header(
            out,
            format,
            l64,
            "vectorField",
            Some("constant/polyMesh"),
            "points",
            None,
        );
        match format {
            Format::Ascii => {
                let mut s = format!("\n{}\n(\n", self.points.len());
                for p in &self.points {
                    let _ = writeln!(s, "({} {} {})", fmt_f64(p[0]), fmt_f64(p[1]), fmt_f64(p[2]));
                }
                s.push_str(")\n");
                out.extend_from_slice(s.as_bytes());
            }
            Format::Binary => {
                out.extend_from_slice(format!("\n{}\n", self.points.len()).as_bytes());
                if !self.points.is_empty() {
                    out.push(b'(');
                    for p in &self.points {
                        for c in p {
                            out.extend_from_slice(&c.to_le_bytes());
                        }
                    }
                    out.push(b')');
                }
            }
        }
        footer(out);
        // faces
        let out = &mut files.faces;
        match format {
            Format::Ascii => {
                write_header(out, format, l64, "faceList", Some("constant/polyMesh"), "faces", None);
                let mut s = format!("\n{}\n(\n", self.faces.len());
                for f in &self.faces {
                    let _ = write!(s, "{}(", f.len());
                    for (i, p) in f.iter().enumerate() {
                        let _ = write!(s, "{}{p}", if i > 0 { " " } else { "" });
                    }
                    s.push_str(")\n");
                }
                s.push_str(")\n");
                out.extend_from_slice(s.as_bytes());
            }
            Format::Binary => {
                write_header(
                    out,
                    format,
                    l64,
                    "faceCompactList",
                    Some("constant/polyMesh"),
                    "faces",
                    None,
                );
                let mut offsets = Vec::with_capacity(self.faces.len() + 1);
                offsets.push(0);
                for f in &self.faces {
                    offsets.push(offsets[offsets.len() - 1] + f.len());
                }
                let elems: Vec<usize> = self.faces.iter().flatten().copied().collect();
                write_labels(out, &offsets, format, l64);
                write_labels(out, &elems, format, l64);
            }
        }
        footer(out);
        for (out, what, v) in [
            (&mut files.owner, "owner", &self.owner),
            (&mut files.neighbour, "neighbour", &self.neighbour),
        ] {
            write_header(
                out,
                format,
                l64,
                "labelList",
                Some("constant/polyMesh"),
                what,
                Some(&note),
            );
            if format == Format::Ascii {
                out.push(b'\n');
            }
            write_labels(out, v, format, l64);
            footer(out);
        }
        // boundary (always ASCII content)
        let out = &mut files.boundary;
        write_header(
            out,
            format,
            l64,
            "polyBoundaryMesh",
            Some("constant/polyMesh"),
            "boundary",
            None,
        );
        let mut s = format!("{}\n(\n", self.patches.len());
        for p in &self.patches {
            s.push_str("    ");
            write_name(&mut s, &p.name);
            let _ = writeln!(s, "\n    {{\n        type            {};", p.kind);
            if !p.in_groups.is_empty() {
                let _ = writeln!(
                    s,
                    "        inGroups        {}({});",
                    p.in_groups.len(),
                    p.in_groups.join(" ")
                );
            }
            let _ = writeln!(
                s,
                "        nFaces          {};\n        startFace       {};\n    }}",
                p.n_faces, p.start_face
            );
        }
        s.push_str(")\n");
        out.extend_from_slice(s.as_bytes());
        footer(out);
        files
    }

    /// Write `dir/{points,faces,owner,neighbour,boundary}` (creating `dir`).
    pub fn write(&self, dir: &Path, format: Format) -> std::io::Result<()> {
        std::fs::create_dir_all(dir)?;
        let f = self.to_files(format);
        for (name, bytes) in [
            ("points", &f.points),
            ("faces", &f.faces),
            ("owner", &f.owner),
            ("neighbour", &f.neighbour),
            ("boundary", &f.boundary),
        ] {
            write_atomic(&dir.join(name), bytes)?;
        }
        Ok(())
    }
}

/// Order-independent key of an edge from the bit patterns of its end points.
fn edge_key(p: Vec2, q: Vec2) -> [u64; 4] {
    let a = [p.x.to_bits(), p.y.to_bits()];
    let b = [q.x.to_bits(), q.y.to_bits()];
    if a <= b {
        [a[0], a[1], b[0], b[1]]
    } else {
        [b[0], b[1], a[0], a[1]]
    }
}

/// The `FoamFile` header of a file (format, class, arch, object…); defaults (ASCII, no class)
/// when the file has none.
pub fn parse_header(data: &[u8], file: &str) -> Result<FoamHeader, ReadError> {
    Lexer::new(data, file).header()
}

/// Read a one-cell-layer OpenFOAM case's `constant/polyMesh` as a 2D [`Mesh`].
pub fn read_polymesh_2d(case: &Path) -> Result<Mesh, ReadError> {
    PolyMesh::read_case(case)?.to_mesh_2d()
}

// ------------------------------------------------------------------------------------------------
// fields
// ------------------------------------------------------------------------------------------------

/// The value type of a field: `scalar` (`f64`) or `vector` (`[f64; 3]`).
pub trait FieldValue: Copy + PartialEq + fmt::Debug {
    /// Number of components (1 or 3).
    const N: usize;
    /// `scalar` or `vector` (as in `List<scalar>`).
    const TYPE_NAME: &'static str;
    /// `volScalarField` or `volVectorField`.
    const FIELD_CLASS: &'static str;
    fn from_components(c: &[f64]) -> Self;
    fn component(&self, i: usize) -> f64;
}

impl FieldValue for f64 {
    const N: usize = 1;
    const TYPE_NAME: &'static str = "scalar";
    const FIELD_CLASS: &'static str = "volScalarField";
    fn from_components(c: &[f64]) -> Self {
        c[0]
    }
    fn component(&self, _: usize) -> f64 {
        *self
    }
}

impl FieldValue for [f64; 3] {
    const N: usize = 3;
    const TYPE_NAME: &'static str = "vector";
    const FIELD_CLASS: &'static str = "volVectorField";
    fn from_components(c: &[f64]) -> Self {
        [c[0], c[1], c[2]]
    }
    fn component(&self, i: usize) -> f64 {
        self[i]
    }
}

/// `uniform v` or `nonuniform List<…> N(…)`.
#[derive(Debug, Clone, PartialEq)]
pub enum Values<T> {
    Uniform(T),
    NonUniform(Vec<T>),
}

impl<T: Copy> Values<T> {
    /// One value per element of an `n`-element set (a nonuniform list is returned as it is).
    pub fn expand(&self, n: usize) -> Vec<T> {
        match self {
            Values::Uniform(v) => vec![*v; n],
            Values::NonUniform(v) => v.clone(),
        }
    }

    /// Number of values of a nonuniform list (`None` for a uniform value).
    pub fn list_len(&self) -> Option<usize> {
        match self {
            Values::Uniform(_) => None,
            Values::NonUniform(v) => Some(v.len()),
        }
    }
}

/// One `boundaryField` entry.
#[derive(Debug, Clone, PartialEq)]
pub enum PatchField<T> {
    FixedValue(Values<T>),
    ZeroGradient,
    Empty,
    Calculated(Values<T>),
    FixedGradient {
        gradient: Values<T>,
        value: Option<Values<T>>,
    },
    /// Any other type, kept by name with its `value` if it has one (other keywords are dropped).
    Other {
        kind: String,
        value: Option<Values<T>>,
    },
}

impl<T> PatchField<T> {
    /// The `type` keyword.
    pub fn kind(&self) -> &str {
        match self {
            PatchField::FixedValue(_) => "fixedValue",
            PatchField::ZeroGradient => "zeroGradient",
            PatchField::Empty => "empty",
            PatchField::Calculated(_) => "calculated",
            PatchField::FixedGradient { .. } => "fixedGradient",
            PatchField::Other { kind, .. } => kind,
        }
    }

    /// The `value` entry, if any.
    pub fn value(&self) -> Option<&Values<T>> {
        match self {
            PatchField::FixedValue(v) | PatchField::Calculated(v) => Some(v),
            PatchField::FixedGradient { value, .. } | PatchField::Other { value, .. } => value.as_ref(),
            PatchField::ZeroGradient | PatchField::Empty => None,
        }
    }
}

/// A `volScalarField` / `volVectorField` file.
#[derive(Debug, Clone, PartialEq)]
pub struct VolField<T> {
    /// `object` of the header (the field name).
    pub object: String,
    /// `location` of the header (the time directory), if any.
    pub location: Option<String>,
    /// Exponents of kg, m, s, K, mol, A, cd.
    pub dimensions: [f64; 7],
    pub internal: Values<T>,
    /// Patch name (or regular expression, as written) and its entry, in file order.
    pub boundary: Vec<(String, PatchField<T>)>,
}

pub type VolScalarField = VolField<f64>;
pub type VolVectorField = VolField<[f64; 3]>;

struct FieldLocs {
    internal: usize,
    patches: Vec<usize>,
}

impl<T: FieldValue> VolField<T> {
    pub fn new(object: &str, dimensions: [f64; 7], internal: Values<T>) -> Self {
        VolField {
            object: object.to_string(),
            location: None,
            dimensions,
            internal,
            boundary: Vec::new(),
        }
    }

    /// The entry of patch `name` (exact name match).
    pub fn patch(&self, name: &str) -> Option<&PatchField<T>> {
        self.boundary.iter().find(|(n, _)| n == name).map(|(_, p)| p)
    }

    pub fn read(path: &Path) -> Result<Self, ReadError> {
        let data = read_file(path)?;
        Self::parse(&data, &path.display().to_string())
    }

    /// Read and check the sizes: `n_cells` internal values, and for every `(patch, n_faces)`
    /// with an entry of that exact name, `n_faces` values in its nonuniform lists.
    pub fn read_checked(path: &Path, n_cells: usize, patches: &[(&str, usize)]) -> Result<Self, ReadError> {
        let data = read_file(path)?;
        Self::parse_checked(&data, &path.display().to_string(), n_cells, patches)
    }

    pub fn parse(data: &[u8], file: &str) -> Result<Self, ReadError> {
        Self::parse_impl(data, file).map(|(f, _)| f)
    }

    /// [`VolField::parse`] with the size checks of [`VolField::read_checked`].
    pub fn parse_checked(
        data: &[u8],
        file: &str,
        n_cells: usize,
        patches: &[(&str, usize)],
    ) -> Result<Self, ReadError> {
        let (f, locs) = Self::parse_impl(data, file)?;
        let mut lx = Lexer::new(data, file);
        lx.header()?;
        if let Some(n) = f.internal.list_len() {
            if n != n_cells {
                return Err(lx.err(
                    locs.internal,
                    format!("internalField has {n} values for {n_cells} cells"),
                ));
            }
        }
        for ((name, pf), &at) in f.boundary.iter().zip(&locs.patches) {
            if let Some(&(_, size)) = patches.iter().find(|(p, _)| p == name) {
                let lists = [
                    pf.value(),
                    if let PatchField::FixedGradient { gradient, .. } = pf {
                        Some(gradient)
                    } else {
                        None
                    },
                ];
                for v in lists.into_iter().flatten() {
                    if let Some(n) = v.list_len() {
                        if n != size {
                            return Err(lx.err(at, format!("patch `{name}` has {n} values for {size} faces")));
                        }
                    }
                }
            }
        }
        Ok(f)
    }

    fn parse_impl(data: &[u8], file: &str) -> R<(Self, FieldLocs)> {
        let mut lx = Lexer::new(data, file);
        let h = lx.header()?;
        if !h.class.is_empty() && h.class != T::FIELD_CLASS {
            return Err(lx.err(0, format!("class is `{}`, expected `{}`", h.class, T::FIELD_CLASS)));
        }
        let mut dims = None;
        let mut internal = None;
        let mut boundary = None;
        let mut locs = FieldLocs {
            internal: 0,
            patches: Vec::new(),
        };
        while let Some((t, at)) = lx.next()? {
            let key = match t {
                Tok::W(k) => k,
                _ => return Err(lx.err(at, format!("expected a keyword, found {}", show(t)))),
            };
            if key.starts_with('#') || key.starts_with('$') {
                return Err(lx.err(at, format!("`{key}`: directives and macros are not supported")));
            }
            match key {
                "dimensions" => {
                    lx.punct(b'[')?;
                    let mut d = Vec::new();
                    loop {
                        if let Some((Tok::P(b']'), _)) = lx.peek()? {
                            lx.next()?;
                            break;
                        }
                        if d.len() == 7 {
                            return Err(lx.err(at, "more than 7 dimension exponents"));
                        }
                        d.push(lx.scalar()?);
                    }
                    if d.len() != 5 && d.len() != 7 {
                        return Err(lx.err(at, format!("{} dimension exponents (5 or 7 expected)", d.len())));
                    }
                    let mut dd = [0.0; 7];
                    dd[..d.len()].copy_from_slice(&d);
                    dims = Some(dd);
                    lx.punct(b';')?;
                }
                "internalField" => {
                    locs.internal = at;
                    internal = Some(field_values::<T>(&mut lx)?);
                    lx.punct(b';')?;
                }
                "boundaryField" => {
                    lx.punct(b'{')?;
                    let mut b = Vec::new();
                    loop {
                        let (t, pat) = lx.tok("a patch name or `}`")?;
                        let name = match t {
                            Tok::P(b'}') => break,
                            Tok::W(w) | Tok::S(w) => w,
                            _ => return Err(lx.err(pat, format!("expected a patch name, found {}", show(t)))),
                        };
                        if name.starts_with('#') || name.starts_with('$') {
                            return Err(lx.err(pat, format!("`{name}`: directives and macros are not supported")));
                        }
                        lx.punct(b'{')?;
                        b.push((name.to_string(), patch_field::<T>(&mut lx, name, pat)?));
                        locs.patches.push(pat);
                    }
                    boundary = Some(b);
                }
                _ => lx.skip_value()?,
            }
        }
        let end = data.len();
        let f = VolField {
            object: h.object,
            location: h.location,
            dimensions: dims.ok_or_else(|| lx.err(end, "no `dimensions` entry"))?,
            internal: internal.ok_or_else(|| lx.err(end, "no `internalField` entry"))?,
            boundary: boundary.ok_or_else(|| lx.err(end, "no `boundaryField` entry"))?,
        };
        Ok((f, locs))
    }

    /// The file's bytes in `format`.
    pub fn to_bytes(&self, format: Format) -> Vec<u8> {
        let mut out = Vec::new();
        write_header(
            &mut out,
            format,
            false,
            T::FIELD_CLASS,
            self.location.as_deref(),
            &self.object,
            None,
        );
        let mut s = String::from("dimensions      [");
        for (i, d) in self.dimensions.iter().enumerate() {
            let _ = write!(s, "{}{}", if i > 0 { " " } else { "" }, fmt_f64(*d));
        }
        s.push_str("];\n\n\ninternalField   ");
        out.extend_from_slice(s.as_bytes());
        write_values(&mut out, &self.internal, format);
        out.extend_from_slice(b";\n\nboundaryField\n{\n");
        for (name, pf) in &self.boundary {
            let mut s = String::from("    ");
            write_name(&mut s, name);
            let _ = write!(s, "\n    {{\n        type            {};\n", pf.kind());
            out.extend_from_slice(s.as_bytes());
            let mut entry = |key: &str, v: &Values<T>| {
                out.extend_from_slice(format!("        {key:<16}").as_bytes());
                write_values(&mut out, v, format);
                out.extend_from_slice(b";\n");
            };
            match pf {
                PatchField::FixedGradient { gradient, value } => {
                    entry("gradient", gradient);
                    if let Some(v) = value {
                        entry("value", v);
                    }
                }
                _ => {
                    if let Some(v) = pf.value() {
                        entry("value", v);
                    }
                }
            }
            out.extend_from_slice(b"    }\n");
        }
        out.extend_from_slice(b"}\n");
        footer(&mut out);
        out
    }

    /// Write the file (through a temporary file and a rename).
    pub fn write(&self, path: &Path, format: Format) -> std::io::Result<()> {
        write_atomic(path, &self.to_bytes(format))
    }
}

fn write_value<T: FieldValue>(s: &mut String, v: &T) {
    if T::N == 1 {
        s.push_str(&fmt_f64(v.component(0)));
    } else {
        s.push('(');
        for i in 0..T::N {
            let _ = write!(s, "{}{}", if i > 0 { " " } else { "" }, fmt_f64(v.component(i)));
        }
        s.push(')');
    }
}

fn write_values<T: FieldValue>(out: &mut Vec<u8>, v: &Values<T>, format: Format) {
    match v {
        Values::Uniform(x) => {
            let mut s = String::from("uniform ");
            write_value(&mut s, x);
            out.extend_from_slice(s.as_bytes());
        }
        Values::NonUniform(list) if list.is_empty() => match format {
            Format::Ascii => out.extend_from_slice(b"nonuniform 0()"),
            Format::Binary => out.extend_from_slice(b"nonuniform 0"),
        },
        Values::NonUniform(list) => {
            out.extend_from_slice(format!("nonuniform List<{}> \n{}\n(", T::TYPE_NAME, list.len()).as_bytes());
            match format {
                Format::Ascii => {
                    let mut s = String::from("\n");
                    for x in list {
                        write_value(&mut s, x);
                        s.push('\n');
                    }
                    s.push_str(")\n");
                    out.extend_from_slice(s.as_bytes());
                }
                Format::Binary => {
                    for x in list {
                        for i in 0..T::N {
                            out.extend_from_slice(&x.component(i).to_le_bytes());
                        }
                    }
                    out.push(b')');
                }
            }
        }
    }
}

fn field_values<T: FieldValue>(lx: &mut Lexer) -> R<Values<T>> {
    let (w, at) = lx.word("`uniform` or `nonuniform`")?;
    match w {
        "uniform" => Ok(Values::Uniform(lx.value::<T>()?)),
        "nonuniform" => {
            if let Some((Tok::W(tag), tat)) = lx.peek()? {
                if tag.starts_with("List<") {
                    lx.next()?;
                    if tag != format!("List<{}>", T::TYPE_NAME) {
                        return Err(lx.err(tat, format!("`{tag}` in a {} field", T::FIELD_CLASS)));
                    }
                }
            }
            Ok(Values::NonUniform(lx.values::<T>("the value list")?))
        }
        _ if w.starts_with('$') || w.starts_with('#') => {
            Err(lx.err(at, format!("`{w}`: directives and macros are not supported")))
        }
        _ => Err(lx.err(at, format!("expected `uniform` or `nonuniform`, found `{w}`"))),
    }
}

fn patch_field<T: FieldValue>(lx: &mut Lexer, name: &str, at: usize) -> R<PatchField<T>> {
    let mut kind = None;
    let mut value = None;
    let mut gradient = None;
    loop {
        let (t, kat) = lx.tok("a patch entry or `}`")?;
        let key = match t {
            Tok::P(b'}') => break,
            Tok::W(k) => k,
            _ => return Err(lx.err(kat, format!("expected a patch entry, found {}", show(t)))),
        };
        match key {
            "type" => {
                kind = Some(lx.word("the patch type")?.0.to_string());
                lx.punct(b';')?;
            }
            "value" => {
                value = Some(field_values::<T>(lx)?);
                lx.punct(b';')?;
            }
            "gradient" => {
                gradient = Some(field_values::<T>(lx)?);
                lx.punct(b';')?;
            }
            _ if key.starts_with('#') || key.starts_with('$') => {
                return Err(lx.err(kat, format!("`{key}`: directives and macros are not supported")))
            }
            _ => lx.skip_value()?,
        }
    }
    let kind = kind.ok_or_else(|| lx.err(at, format!("patch `{name}` has no `type`")))?;
    let need = |v: Option<Values<T>>, what: &str| {
        v.ok_or_else(|| lx.err(at, format!("patch `{name}` of type {kind} has no `{what}`")))
    };
    let k = kind.clone();
    Ok(match k.as_str() {
        "fixedValue" => PatchField::FixedValue(need(value, "value")?),
        "calculated" => PatchField::Calculated(need(value, "value")?),
        "zeroGradient" => PatchField::ZeroGradient,
        "empty" => PatchField::Empty,
        "fixedGradient" => PatchField::FixedGradient {
            gradient: need(gradient, "gradient")?,
            value,
        },
        _ => PatchField::Other { kind, value },
    })
}

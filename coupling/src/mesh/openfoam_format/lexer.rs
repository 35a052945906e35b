//! The reading side's ground floor: [`ReadError`] and its [`Location`], the `FoamFile` header
//! ([`FoamHeader`], [`Format`]), and the tokenizer every OpenFOAM file reader here runs on (words,
//! quoted strings, punctuation, comments; lists in all of OpenFOAM's ASCII and binary forms).

use super::fields::FieldValue;
use crate::CouplingError;
use std::fmt;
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
pub(super) enum Tok<'a> {
    /// one of `( ) { } [ ] ;`
    P(u8),
    /// a word or number
    W(&'a str),
    /// a quoted string (without the quotes)
    S(&'a str),
}

pub(super) fn show(t: Tok) -> String {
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

pub(super) struct Lexer<'a> {
    data: &'a [u8],
    pos: usize,
    file: &'a str,
    binary: bool,
    label_bytes: usize,
    scalar_bytes: usize,
    /// entries that `N{value}` lists may still expand to
    uniform_budget: usize,
}

pub(super) type R<T> = Result<T, ReadError>;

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
    pub(super) fn new(data: &'a [u8], file: &'a str) -> Self {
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

    pub(super) fn err(&self, at: usize, msg: impl Into<String>) -> ReadError {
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

    pub(super) fn next(&mut self) -> R<Option<(Tok<'a>, usize)>> {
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

    pub(super) fn peek(&mut self) -> R<Option<(Tok<'a>, usize)>> {
        let save = self.pos;
        let t = self.next();
        self.pos = save;
        t
    }

    /// Position of the next token (after whitespace and comments).
    pub(super) fn here(&mut self) -> R<usize> {
        self.skip_ws()?;
        Ok(self.pos)
    }

    pub(super) fn tok(&mut self, what: &str) -> R<(Tok<'a>, usize)> {
        match self.next()? {
            Some(t) => Ok(t),
            None => Err(self.err(self.data.len(), format!("unexpected end of file, expected {what}"))),
        }
    }

    pub(super) fn punct(&mut self, c: u8) -> R<usize> {
        let want = format!("`{}`", c as char);
        let (t, at) = self.tok(&want)?;
        if t == Tok::P(c) {
            Ok(at)
        } else {
            Err(self.err(at, format!("expected {want}, found {}", show(t))))
        }
    }

    /// A word or a quoted string.
    pub(super) fn word(&mut self, what: &str) -> R<(&'a str, usize)> {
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

    pub(super) fn label(&mut self) -> R<i64> {
        self.parsed("an integer")
    }

    pub(super) fn scalar(&mut self) -> R<f64> {
        self.parsed("a number")
    }

    pub(super) fn expect_end(&mut self) -> R<()> {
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
    pub(super) fn list<T: Clone>(
        &mut self,
        what: &str,
        contiguous: bool,
        raw_size: usize,
        ascii: impl FnMut(&mut Self) -> R<T>,
        raw: impl Fn(&[u8]) -> T,
        check: impl FnMut(usize, &T) -> Result<(), String>,
    ) -> R<Vec<T>> {
        let (t, at) = self.tok(what)?;
        let n = match t {
            Tok::W(w) => match w.parse::<u64>().ok().and_then(|n| usize::try_from(n).ok()) {
                Some(n) => n,
                None => return Err(self.err(at, format!("expected the size of {what}, found {}", show(t)))),
            },
            Tok::P(b'(') if !(self.binary && contiguous) => return self.unsized_list(what, ascii, check),
            _ => return Err(self.err(at, format!("expected {what}, found {}", show(t)))),
        };
        if self.binary && contiguous {
            return self.binary_list(what, n, at, raw_size, raw, check);
        }
        self.sized_list(what, n, at, contiguous, ascii, check)
    }

    /// The entries and the `)` of a `(…)` list without a size, after its `(`.
    fn unsized_list<T>(
        &mut self,
        what: &str,
        mut ascii: impl FnMut(&mut Self) -> R<T>,
        mut check: impl FnMut(usize, &T) -> Result<(), String>,
    ) -> R<Vec<T>> {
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

    /// The `n` entries (`raw_size` bytes each) of a binary list after its size (read at `at`): a
    /// `(raw)` block, or nothing (or `()`) for an empty list.
    fn binary_list<T>(
        &mut self,
        what: &str,
        n: usize,
        at: usize,
        raw_size: usize,
        raw: impl Fn(&[u8]) -> T,
        mut check: impl FnMut(usize, &T) -> Result<(), String>,
    ) -> R<Vec<T>> {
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
        Ok(v)
    }

    /// The `n` entries of a text list after its size (read at `at`): `(…)`, or `{v}` for a
    /// `contiguous` list.
    fn sized_list<T: Clone>(
        &mut self,
        what: &str,
        n: usize,
        at: usize,
        contiguous: bool,
        mut ascii: impl FnMut(&mut Self) -> R<T>,
        mut check: impl FnMut(usize, &T) -> Result<(), String>,
    ) -> R<Vec<T>> {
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

    pub(super) fn labels(&mut self, what: &str, check: impl FnMut(usize, &i64) -> Result<(), String>) -> R<Vec<i64>> {
        let lb = self.label_bytes;
        self.list(what, true, lb, |lx| lx.label(), dec_label, check)
    }

    pub(super) fn vectors(
        &mut self,
        what: &str,
        check: impl FnMut(usize, &[f64; 3]) -> Result<(), String>,
    ) -> R<Vec<[f64; 3]>> {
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

    pub(super) fn value<T: FieldValue>(&mut self) -> R<T> {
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

    pub(super) fn values<T: FieldValue>(&mut self, what: &str) -> R<Vec<T>> {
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
    pub(super) fn skip_value(&mut self) -> R<()> {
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
    pub(super) fn header(&mut self) -> R<FoamHeader> {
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

/// The `FoamFile` header of a file (format, class, arch, object…); defaults (ASCII, no class)
/// when the file has none.
pub fn parse_header(data: &[u8], file: &str) -> Result<FoamHeader, ReadError> {
    Lexer::new(data, file).header()
}

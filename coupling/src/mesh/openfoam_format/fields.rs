//! Fields: [`VolField`] ([`VolScalarField`], [`VolVectorField`]) with its internal [`Values`] and
//! one [`PatchField`] per `boundaryField` entry, read and written in ASCII or binary.

use super::lexer::{read_file, show, Format, Lexer, ReadError, Tok, R};
use super::write::{fmt_f64, footer, write_header, write_name};
use crate::write_atomic;
use std::fmt;
use std::fmt::Write as _;
use std::path::Path;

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

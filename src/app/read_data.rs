//! LAMMPS/LIGGGHTS data files for `[particles] read_data`: the start state a LIGGGHTS user already has (and the
//! one `seepdem bench --write-data` writes for the peers), read as LAMMPS' `read_data` reads `atom_style sphere`.
//!
//! What is read: the header's `N atoms` and the box (`xlo xhi`, `ylo yhi`, `zlo zhi`); the `Atoms` section, one
//! line per particle `atom-ID atom-type diameter density x y z` with optional image flags `ix iy iz` (an
//! `Atoms # sphere` style comment, if there, must say `sphere`); and an optional `Velocities` section,
//! `atom-ID vx vy vz wx wy wz` (LAMMPS' sphere velocities: translational, then angular). `Masses` and the pair
//! coefficient sections carry nothing a sphere needs and are skipped. The density is applied with the scenario's
//! mass convention (`particles.mass_convention`): LAMMPS gives a 2D sphere the sphere's mass, PFC2D a disc of unit
//! thickness. Anything else — a triclinic box, bonds, another atom style, a short or unreadable line, an atom
//! counted twice or missing — is an error naming the line.

use std::collections::BTreeMap;
use std::path::Path;

/// One atom of a data file.
#[derive(Clone, Debug, PartialEq)]
pub struct DataAtom {
    pub id: u64,
    pub diameter: f64,
    pub density: f64,
    pub pos: [f64; 3],
    pub vel: [f64; 3],
    pub omega: [f64; 3],
}

/// A data file's atoms, in the order of their ids, and its box.
#[derive(Clone, Debug, PartialEq)]
pub struct DataFile {
    pub atoms: Vec<DataAtom>,
    pub lo: [f64; 3],
    pub hi: [f64; 3],
}

/// Sections whose contents a sphere does not need (skipped).
const SKIPPED: [&str; 3] = ["Masses", "Pair Coeffs", "PairIJ Coeffs"];

/// Sections of the data file format that describe what seepdem's particles do not have.
const REFUSED: [&str; 12] = [
    "Bonds",
    "Angles",
    "Dihedrals",
    "Impropers",
    "Bond Coeffs",
    "Angle Coeffs",
    "Dihedral Coeffs",
    "Improper Coeffs",
    "Ellipsoids",
    "Lines",
    "Triangles",
    "Bodies",
];

/// Read a data file.
pub fn read(path: &Path) -> Result<DataFile, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("reading {}: {e}", path.display()))?;
    parse(&text, &path.display().to_string())
}

/// Parse a data file's text (`name` is used in the messages).
pub fn parse(text: &str, name: &str) -> Result<DataFile, String> {
    let lines: Vec<&str> = text.lines().collect();
    let (n_atoms, lo, hi, k) = header(&lines, name)?;
    let (mut atoms, velocities) = sections(&lines, k, name)?;
    if atoms.len() != n_atoms {
        return Err(format!(
            "{name}: the header says {n_atoms} atoms, the Atoms section has {}",
            atoms.len()
        ));
    }
    for (id, (v, w)) in velocities {
        let (a, _) = atoms
            .get_mut(&id)
            .ok_or_else(|| format!("{name}: Velocities names atom {id}, which the Atoms section does not have"))?;
        a.vel = v;
        a.omega = w;
    }
    Ok(DataFile {
        atoms: atoms.into_values().map(|(a, _)| a).collect(),
        lo,
        hi,
    })
}

/// A line's content: its words before any comment.
fn content(l: &str) -> String {
    l.split('#').next().unwrap_or("").trim().to_string()
}

/// The header, from the second line (the first is a comment) to the first section keyword: the atom count, the
/// box (z from −0.5 to 0.5 where a 2D file gives none) and the index of the first line after it.
fn header(lines: &[&str], name: &str) -> Result<(usize, [f64; 3], [f64; 3], usize), String> {
    let at = |line: usize, m: String| format!("{name}:{line}: {m}");
    let mut n_atoms: Option<usize> = None;
    let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
    let mut have_box = [false; 3];
    let mut k = 1;
    while k < lines.len() {
        let c = content(lines[k]);
        if c.is_empty() {
            k += 1;
            continue;
        }
        if section_name(&c).is_some() {
            break;
        }
        let words: Vec<&str> = c.split_whitespace().collect();
        let num = |s: &str| -> Result<f64, String> {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| at(k + 1, format!("`{s}` is not a number")))
        };
        match words.as_slice() {
            [n, "atoms"] => {
                n_atoms = Some(
                    n.parse()
                        .map_err(|_| at(k + 1, format!("`{n}` is not a count of atoms")))?,
                );
            }
            [a, b, axis @ ("xlo" | "ylo" | "zlo"), _] => {
                let d = (axis.as_bytes()[0] - b'x') as usize;
                lo[d] = num(a)?;
                hi[d] = num(b)?;
                if hi[d] <= lo[d] {
                    return Err(at(
                        k + 1,
                        format!("the box's {axis} side is empty: {} ≥ {}", lo[d], hi[d]),
                    ));
                }
                have_box[d] = true;
            }
            [_, _, _, "xy", "xz", "yz"] => {
                return Err(at(
                    k + 1,
                    "a triclinic box (xy xz yz) is not read: give an orthogonal box".into(),
                ));
            }
            [n, kind @ ("bonds" | "angles" | "dihedrals" | "impropers")] if *n != "0" => {
                return Err(at(k + 1, format!("{n} {kind}: seepdem reads spheres, not molecules")));
            }
            // type counts, zero bond counts and the like say nothing a sphere needs
            [_, .., last] if last.chars().all(|c| c.is_ascii_lowercase()) => {}
            _ => return Err(at(k + 1, format!("unknown header line `{c}`"))),
        }
        k += 1;
    }
    let n_atoms = n_atoms.ok_or_else(|| format!("{name}: the header has no `N atoms` line"))?;
    if let Some(d) = (0..2).find(|&d| !have_box[d]) {
        return Err(format!("{name}: the header has no `{0}lo {0}hi` line", ["x", "y"][d]));
    }
    if !have_box[2] {
        (lo[2], hi[2]) = (-0.5, 0.5);
    }
    Ok((n_atoms, lo, hi, k))
}

type Atoms = BTreeMap<u64, (DataAtom, usize)>;
type Velocities = BTreeMap<u64, ([f64; 3], [f64; 3])>;

/// The sections from line `k` on: a keyword line, a blank line, then its lines up to the next keyword. The atoms
/// (with their line) and the velocities by id; sections a sphere does not need are skipped, those of molecules
/// and bodies refused.
fn sections(lines: &[&str], mut k: usize, name: &str) -> Result<(Atoms, Velocities), String> {
    let at = |line: usize, m: String| format!("{name}:{line}: {m}");
    let mut atoms = Atoms::new();
    let mut velocities = Velocities::new();
    while k < lines.len() {
        let c = content(lines[k]);
        if c.is_empty() {
            k += 1;
            continue;
        }
        let Some(section) = section_name(&c) else {
            return Err(at(
                k + 1,
                format!("`{c}` is neither a section keyword nor in a section"),
            ));
        };
        if section == "Atoms" {
            if let Some(style) = lines[k].split('#').nth(1).map(str::trim).filter(|s| !s.is_empty()) {
                if style != "sphere" {
                    return Err(at(
                        k + 1,
                        format!(
                            "atom style `{style}`: seepdem reads `atom_style sphere` (id type diameter density x y z)"
                        ),
                    ));
                }
            }
        }
        if REFUSED.contains(&section) {
            return Err(at(
                k + 1,
                format!("a `{section}` section: seepdem reads spheres, not molecules or bodies"),
            ));
        }
        k += 1;
        while k < lines.len() {
            let c = content(lines[k]);
            if section_name(&c).is_some() {
                break;
            }
            if c.is_empty() {
                k += 1;
                continue;
            }
            let l = Line {
                words: c.split_whitespace().collect(),
                line: k + 1,
                name,
            };
            match section {
                "Atoms" => {
                    let a = l.atom()?;
                    if let Some((_, first)) = atoms.get(&a.id) {
                        return Err(l.err(format!("atom {} is already on line {first}", a.id)));
                    }
                    atoms.insert(a.id, (a, l.line));
                }
                "Velocities" => {
                    let (id, v, w) = l.velocity()?;
                    if velocities.insert(id, (v, w)).is_some() {
                        return Err(l.err(format!("atom {id}'s velocity is given twice")));
                    }
                }
                _ => {} // a skipped section
            }
            k += 1;
        }
    }
    Ok((atoms, velocities))
}

/// One line of a section: its words, its number (from 1) and the file's name, for the messages.
struct Line<'a> {
    words: Vec<&'a str>,
    line: usize,
    name: &'a str,
}

impl Line<'_> {
    fn err(&self, m: String) -> String {
        format!("{}:{}: {m}", self.name, self.line)
    }

    /// Column `i` as a finite number.
    fn num(&self, i: usize) -> Result<f64, String> {
        self.words[i]
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.err(format!("column {}: `{}` is not a number", i + 1, self.words[i])))
    }

    /// The first column as an atom id (a positive integer).
    fn id(&self) -> Result<u64, String> {
        self.words[0]
            .parse::<u64>()
            .ok()
            .filter(|&i| i > 0)
            .ok_or_else(|| self.err(format!("`{}` is not an atom id (a positive integer)", self.words[0])))
    }

    /// An `atom_style sphere` line: `id type diameter density x y z` (and optionally the image flags).
    fn atom(&self) -> Result<DataAtom, String> {
        let words = &self.words;
        if words.len() != 7 && words.len() != 10 {
            return Err(self.err(format!(
                "{} columns: an atom_style sphere line is `id type diameter density x y z` (and optionally ix iy iz)",
                words.len()
            )));
        }
        let a = DataAtom {
            id: self.id()?,
            diameter: self.num(2)?,
            density: self.num(3)?,
            pos: [self.num(4)?, self.num(5)?, self.num(6)?],
            vel: [0.0; 3],
            omega: [0.0; 3],
        };
        if a.diameter <= 0.0 {
            return Err(self.err(format!("diameter {}: a sphere needs a positive one", a.diameter)));
        }
        if a.density <= 0.0 {
            return Err(self.err(format!("density {}: must be positive", a.density)));
        }
        Ok(a)
    }

    /// A sphere's velocity line: `id vx vy vz wx wy wz`.
    fn velocity(&self) -> Result<(u64, [f64; 3], [f64; 3]), String> {
        if self.words.len() != 7 {
            return Err(self.err(format!(
                "{} columns: a sphere's velocity line is `id vx vy vz wx wy wz`",
                self.words.len()
            )));
        }
        Ok((
            self.id()?,
            [self.num(1)?, self.num(2)?, self.num(3)?],
            [self.num(4)?, self.num(5)?, self.num(6)?],
        ))
    }
}

/// The section a keyword line opens (its words before any comment), if it is one.
fn section_name(content: &str) -> Option<&'static str> {
    const READ: [&str; 2] = ["Atoms", "Velocities"];
    READ.iter()
        .chain(SKIPPED.iter())
        .chain(REFUSED.iter())
        .find(|s| content == **s)
        .copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = "LAMMPS data file\n\n3 atoms\n1 atom types\n\n0 1 xlo xhi\n0 2 ylo yhi\n-0.5 0.5 zlo zhi\n\n\
                      Masses\n\n1 1.0\n\nAtoms # sphere\n\n2 1 0.2 2500 0.5 0.5 0 0 0 0\n1 1 0.1 2500 0.2 0.3 0\n\
                      3 1 0.1 2600 0.8 1.5 0.0\n\nVelocities\n\n3 0.1 -0.2 0 0 0 5\n";

    #[test]
    fn a_sphere_data_file_reads_in_id_order_with_its_box_and_velocities() {
        let d = parse(OK, "t.data").unwrap();
        assert_eq!(d.atoms.iter().map(|a| a.id).collect::<Vec<_>>(), [1, 2, 3]);
        assert_eq!(d.atoms[1].diameter, 0.2);
        assert_eq!(d.atoms[2].density, 2600.0);
        assert_eq!(d.atoms[2].pos, [0.8, 1.5, 0.0]);
        assert_eq!(d.atoms[2].vel, [0.1, -0.2, 0.0]);
        assert_eq!(d.atoms[2].omega, [0.0, 0.0, 5.0]);
        assert_eq!(d.atoms[0].vel, [0.0; 3]);
        assert_eq!((d.lo, d.hi), ([0.0, 0.0, -0.5], [1.0, 2.0, 0.5]));
    }

    #[test]
    fn a_bad_data_file_names_the_line() {
        for (bad, want) in [
            (OK.replace("3 atoms", "4 atoms"), "the header says 4 atoms"),
            (
                OK.replace("Atoms # sphere", "Atoms # atomic"),
                "t.data:14: atom style `atomic`",
            ),
            (OK.replace("0 2 ylo yhi", "0 2 0 xy xz yz"), "t.data:7: a triclinic box"),
            (
                OK.replace("1 1 0.1 2500 0.2 0.3 0\n", "1 1 0.1 2500 0.2 0.3\n"),
                "t.data:17: 6 columns",
            ),
            (
                OK.replace("1 1 0.1 2500 0.2 0.3 0\n", "1 1 0.1 2500 0.2 x 0\n"),
                "t.data:17: column 6",
            ),
            (
                OK.replace("1 1 0.1 2500", "2 1 0.1 2500"),
                "t.data:17: atom 2 is already on line 16",
            ),
            (OK.replace("1 1 0.1 2500", "1 1 0 2500"), "t.data:17: diameter 0"),
            (OK.replace("3 0.1 -0.2", "9 0.1 -0.2"), "Velocities names atom 9"),
            (OK.replace("1 atom types", "1 atom types\n5 bonds"), "t.data:5: 5 bonds"),
            (OK.replace("0 1 xlo xhi\n", ""), "no `xlo xhi` line"),
            (OK.replace("Masses", "Bonds"), "t.data:10: a `Bonds` section"),
        ] {
            let e = parse(&bad, "t.data").unwrap_err();
            assert!(e.contains(want), "{e} (wanted {want})");
        }
    }
}

//! PNG figures a person can look at without ParaView (2D runs): crack map by type, force chains, the stress
//! cross of measurement circles on a grid, cracks against cycle, and a rose diagram of crack orientations.

use crate::app::excavation::Tunnel;
use crate::app::measure::{circle_stress, Stress2};
use crate::dem::math::{Dim, VecN};
use crate::dem::world::World;
use anyhow::{anyhow, Result};
use plotters::prelude::*;
use std::path::Path;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

pub(crate) fn font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bundled DejaVu Sans (assets/fonts, Bitstream Vera licence) is valid TrueType.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// Register the bundled font (for figures drawn elsewhere, e.g. `seepdem study`).
pub fn register_font() {
    font();
}

pub(crate) fn pe<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("drawing a figure: {e:?}")
}

pub(crate) const SIZE: u32 = 900;

/// The x–y extent of a run: its box walls, else its particles.
pub fn extent<D: Dim>(w: &World<D>) -> (f64, f64, f64, f64) {
    let p = &w.particles;
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (x, r) in p.pos.iter().zip(&p.radius) {
        x0 = x0.min(x.get(0) - r);
        x1 = x1.max(x.get(0) + r);
        y0 = y0.min(x.get(1) - r);
        y1 = y1.max(x.get(1) + r);
    }
    (x0, x1, y0, y1)
}

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

fn map_chart<'a, 'b>(
    root: &'a DrawingArea<BitMapBackend<'b>, plotters::coord::Shift>,
    title: &str,
    ext: (f64, f64, f64, f64),
) -> Result<Chart<'a, 'b>> {
    root.fill(&WHITE).map_err(pe)?;
    let (x0, x1, y0, y1) = ext;
    let span = (x1 - x0).max(y1 - y0);
    let mut c = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(65)
        .build_cartesian_2d(x0..x0 + span, y0..y0 + span)
        .map_err(pe)?;
    c.configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(pe)?;
    Ok(c)
}

/// Pixels per metre of a map chart.
fn scale(ext: (f64, f64, f64, f64)) -> f64 {
    let span = (ext.1 - ext.0).max(ext.3 - ext.2);
    (SIZE as f64 - 100.0) / span
}

fn draw_particles<D: Dim>(
    c: &mut Chart<'_, '_>,
    w: &World<D>,
    ext: (f64, f64, f64, f64),
    style: ShapeStyle,
) -> Result<()> {
    let s = scale(ext);
    let p = &w.particles;
    c.draw_series(
        p.pos
            .iter()
            .zip(&p.radius)
            .map(|(x, r)| Circle::new((x.get(0), x.get(1)), ((r * s) as i32).max(1), style)),
    )
    .map_err(pe)?;
    Ok(())
}

fn draw_tunnel(c: &mut Chart<'_, '_>, tunnel: Option<&Tunnel>) -> Result<()> {
    if let Some(t) = tunnel {
        let pts: Vec<(f64, f64)> = (0..=180)
            .map(|k| {
                let a = k as f64 * std::f64::consts::PI / 90.0;
                (t.center[0] + t.r0 * a.cos(), t.center[1] + t.r0 * a.sin())
            })
            .collect();
        c.draw_series(LineSeries::new(pts, BLACK.stroke_width(2))).map_err(pe)?;
    }
    Ok(())
}

pub fn crack_map<D: Dim>(w: &World<D>, tunnel: Option<&Tunnel>, path: &Path) -> Result<()> {
    font();
    let ext = extent(w);
    let root = BitMapBackend::new(path, (SIZE, SIZE)).into_drawing_area();
    let (nt, ns) = (w.broken[0], w.broken[1]);
    let mut c = map_chart(
        &root,
        &format!("Cracks: {nt} tensile (red), {ns} shear (blue){}", stamp(w)),
        ext,
    )?;
    draw_particles(&mut c, w, ext, RGBColor(215, 215, 215).filled())?;
    let s = scale(ext);
    let size = ((0.5 * w.particles.min_radius() * s) as i32).max(2);
    for (tensile, color) in [(true, RED), (false, BLUE)] {
        c.draw_series(
            w.cracks
                .iter()
                .filter(|k| k.tensile == tensile)
                .map(|k| Circle::new((k.pos.get(0), k.pos.get(1)), size, color.filled())),
        )
        .map_err(pe)?
        .label(if tensile { "tensile" } else { "shear" })
        .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
    }
    draw_tunnel(&mut c, tunnel)?;
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(pe)?;
    root.present().map_err(pe)?;
    Ok(())
}

pub fn force_chains<D: Dim>(w: &World<D>, tunnel: Option<&Tunnel>, path: &Path) -> Result<()> {
    font();
    let ext = extent(w);
    let root = BitMapBackend::new(path, (SIZE, SIZE)).into_drawing_area();
    let contacts = w.contacts_xy();
    // compressive normal force of each contact: the force on j along the branch i→j
    let fnorm: Vec<f64> = contacts
        .iter()
        .map(|(_, f, l)| {
            let ln = (l[0] * l[0] + l[1] * l[1]).sqrt();
            (f[0] * l[0] + f[1] * l[1]) / ln
        })
        .collect();
    let fmax = fnorm.iter().cloned().fold(0.0, f64::max);
    let mut c = map_chart(
        &root,
        &format!("Contact force chains (max {:.3e} N/m, compression){}", fmax, stamp(w)),
        ext,
    )?;
    let mut order: Vec<usize> = (0..contacts.len()).filter(|&k| fnorm[k] > 0.0).collect();
    order.sort_by(|&a, &b| fnorm[a].total_cmp(&fnorm[b]));
    for k in order {
        let q = fnorm[k] / fmax;
        let (p, _, l) = &contacts[k];
        let a = (p[0] - 0.5 * l[0], p[1] - 0.5 * l[1]);
        let b = (p[0] + 0.5 * l[0], p[1] + 0.5 * l[1]);
        let shade = (200.0 * (1.0 - q)) as u8;
        let style = RGBColor(shade, shade, shade).stroke_width((1.0 + 5.0 * q) as u32);
        c.draw_series(std::iter::once(PathElement::new(vec![a, b], style)))
            .map_err(pe)?;
    }
    draw_tunnel(&mut c, tunnel)?;
    root.present().map_err(pe)?;
    Ok(())
}

/// Stresses in measurement circles on an n × n grid over the run's extent (circles of radius half the spacing;
/// circles cutting the tunnel or holding fewer than 8 contacts are left out).
pub fn stress_grid<D: Dim>(w: &World<D>, tunnel: Option<&Tunnel>, n: usize) -> Vec<Stress2> {
    let (x0, x1, y0, y1) = extent(w);
    let contacts = w.contacts_xy();
    let (hx, hy) = ((x1 - x0) / n as f64, (y1 - y0) / n as f64);
    let rad = 0.5 * hx.min(hy);
    let mut out = vec![];
    for i in 0..n {
        for j in 0..n {
            let c = [x0 + (i as f64 + 0.5) * hx, y0 + (j as f64 + 0.5) * hy];
            if let Some(t) = tunnel {
                let d = ((c[0] - t.center[0]).powi(2) + (c[1] - t.center[1]).powi(2)).sqrt();
                if d < t.r0 + rad {
                    continue;
                }
            }
            let s = circle_stress(&contacts, c, rad);
            if s.contacts >= 8 {
                out.push(s);
            }
        }
    }
    out
}

pub fn stress_cross<D: Dim>(
    w: &World<D>,
    tunnel: Option<&Tunnel>,
    stresses: &[Stress2],
    n: usize,
    path: &Path,
) -> Result<()> {
    font();
    let ext = extent(w);
    let root = BitMapBackend::new(path, (SIZE, SIZE)).into_drawing_area();
    let smax = stresses.iter().map(|s| s.s1.abs().max(s.s2.abs())).fold(0.0, f64::max);
    let mut c = map_chart(
        &root,
        &format!(
            "Principal stresses in measurement circles (longest {:.2} MPa){}",
            smax / 1e6,
            stamp(w)
        ),
        ext,
    )?;
    draw_particles(&mut c, w, ext, RGBColor(235, 235, 235).filled())?;
    let half = 0.45 * (ext.1 - ext.0).max(ext.3 - ext.2) / n as f64;
    for s in stresses {
        let a = s.angle1_deg.to_radians();
        for (v, ang) in [(s.s1, a), (s.s2, a + std::f64::consts::FRAC_PI_2)] {
            let len = half * v.abs() / smax;
            let (dx, dy) = (len * ang.cos(), len * ang.sin());
            let color = if v >= 0.0 { BLACK } else { RED };
            c.draw_series(std::iter::once(PathElement::new(
                vec![(s.x - dx, s.y - dy), (s.x + dx, s.y + dy)],
                color.stroke_width(2),
            )))
            .map_err(pe)?;
        }
    }
    draw_tunnel(&mut c, tunnel)?;
    root.present().map_err(pe)?;
    Ok(())
}

pub fn cracks_vs_cycle<D: Dim>(w: &World<D>, tunnel: Option<&Tunnel>, path: &Path) -> Result<()> {
    font();
    let root = BitMapBackend::new(path, (SIZE, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let start = tunnel.map(|t| t.cycle).unwrap_or(0);
    let end = w.cycle.max(start + 1);
    let total = (w.broken[0] + w.broken[1]).max(1);
    let mut c = ChartBuilder::on(&root)
        .caption(
            if tunnel.is_some() {
                "Cracks against cycles since excavation"
            } else {
                "Cracks against cycles"
            },
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0u64..end - start, 0u64..total + total / 10 + 1)
        .map_err(pe)?;
    c.configure_mesh()
        .x_desc("cycles")
        .y_desc("cracks")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(pe)?;
    for (name, filter, color) in [
        ("total", None, BLACK),
        ("tensile", Some(true), RED),
        ("shear", Some(false), BLUE),
    ] {
        let mut n = 0u64;
        let mut pts = vec![(0u64, 0u64)];
        for k in w.cracks.iter().filter(|k| k.cycle >= start) {
            if filter.map(|t| t == k.tensile).unwrap_or(true) {
                n += 1;
                pts.push((k.cycle - start, n));
            }
        }
        pts.push((end - start, n));
        c.draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(pe)?
            .label(name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(pe)?;
    root.present().map_err(pe)?;
    Ok(())
}

/// Rose diagram of crack orientations: a crack lies across its broken bond, so its angle is the bond normal's
/// plus 90°, taken modulo 180° and drawn in both directions (10° bins).
pub fn crack_rose<D: Dim>(w: &World<D>, path: &Path) -> Result<()> {
    font();
    let mut bins = [0usize; 18];
    for k in &w.cracks {
        let a = k.normal.get(1).atan2(k.normal.get(0)).to_degrees() + 90.0;
        let a = a.rem_euclid(180.0);
        bins[((a / 10.0) as usize).min(17)] += 1;
    }
    let m = bins.iter().cloned().max().unwrap_or(0).max(1) as f64;
    let root = BitMapBackend::new(path, (700, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let mut c = ChartBuilder::on(&root)
        .caption(
            format!(
                "Crack planes, angle from +x in 10° bins ({} cracks){}",
                w.cracks.len(),
                stamp(w)
            ),
            ("sans-serif", 18),
        )
        .margin(20)
        .build_cartesian_2d(-1.1f64..1.1, -1.1f64..1.1)
        .map_err(pe)?;
    for ring in [0.25, 0.5, 0.75, 1.0] {
        let pts: Vec<(f64, f64)> = (0..=120)
            .map(|k| k as f64 * std::f64::consts::PI / 60.0)
            .map(|a| (ring * a.cos(), ring * a.sin()))
            .collect();
        c.draw_series(LineSeries::new(pts, RGBColor(190, 190, 190)))
            .map_err(pe)?;
        // the radial scale: cracks per 10° bin at each ring
        c.draw_series(std::iter::once(Text::new(
            if (ring * m).fract() == 0.0 {
                format!("{}", ring * m)
            } else {
                format!("{:.2}", ring * m)
            },
            (ring * 0.74, ring * 0.67),
            ("sans-serif", 13).into_font().color(&RGBColor(110, 110, 110)),
        )))
        .map_err(pe)?;
    }
    c.draw_series(std::iter::once(Text::new(
        "rings: cracks per bin; a petal is the planes' direction (the normal turned by 90°)",
        (-1.08, -1.08),
        ("sans-serif", 13),
    )))
    .map_err(pe)?;
    for (b, &count) in bins.iter().enumerate() {
        let r = count as f64 / m;
        for base in [0.0, 180.0] {
            let a0 = (base + b as f64 * 10.0).to_radians();
            let a1 = (base + (b + 1) as f64 * 10.0).to_radians();
            let mut pts = vec![(0.0, 0.0)];
            for k in 0..=5 {
                let a = a0 + (a1 - a0) * k as f64 / 5.0;
                pts.push((r * a.cos(), r * a.sin()));
            }
            c.draw_series(std::iter::once(Polygon::new(
                pts,
                RGBColor(70, 110, 190).mix(0.8).filled(),
            )))
            .map_err(pe)?;
        }
    }
    c.draw_series(std::iter::once(Text::new("0°", (1.02, 0.0), ("sans-serif", 16))))
        .map_err(pe)?;
    c.draw_series(std::iter::once(Text::new("90°", (-0.05, 1.05), ("sans-serif", 16))))
        .map_err(pe)?;
    root.present().map_err(pe)?;
    Ok(())
}

/// All figures of a 2D run into `dir`, and the measurement-circle stresses as CSV. 3D runs: none (ParaView).
pub fn write_all<D: Dim>(w: &World<D>, tunnel: Option<&Tunnel>, dir: &Path) -> Result<Vec<String>> {
    if D::N != 2 || w.particles.is_empty() {
        return Ok(vec![]);
    }
    std::fs::create_dir_all(dir)?;
    let n = 12;
    let stresses = stress_grid(w, tunnel, n);
    crack_map(w, tunnel, &dir.join("crack_map.png"))?;
    force_chains(w, tunnel, &dir.join("force_chains.png"))?;
    stress_cross(w, tunnel, &stresses, n, &dir.join("stress_cross.png"))?;
    cracks_vs_cycle(w, tunnel, &dir.join("cracks_vs_cycle.png"))?;
    crack_rose(w, &dir.join("crack_rose.png"))?;
    let mut csv = String::from("x_m,y_m,sxx_Pa,syy_Pa,sxy_Pa,s1_Pa,s2_Pa,angle1_deg,contacts\n");
    for s in &stresses {
        csv += &format!(
            "{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.6e},{:.3},{}\n",
            s.x, s.y, s.sxx, s.syy, s.sxy, s.s1, s.s2, s.angle1_deg, s.contacts
        );
    }
    crate::app::output::write_atomic(&dir.join("stress_circles.csv"), csv.as_bytes())?;
    Ok([
        "crack_map",
        "force_chains",
        "stress_cross",
        "cracks_vs_cycle",
        "crack_rose",
    ]
    .iter()
    .map(|s| format!("{s}.png"))
    .collect())
}

/// A colour of viridis, the perceptually uniform map (matplotlib's default), t in [0, 1].
fn ramp(t: f64) -> RGBColor {
    use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};
    ViridisRGB.get_color(t.clamp(0.0, 1.0) as f32)
}

/// The model's cycle and time, for every map's title.
fn stamp<D: Dim>(w: &World<D>) -> String {
    format!(" — cycle {}, t = {:.4e} s", w.cycle, w.time)
}

/// Pixels added to the right of a cell map for its colour bar.
const BAR: u32 = 130;

/// A vertical colour bar from `lo` to `hi` with its label (the quantity and its unit).
fn colour_bar(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    lo: f64,
    hi: f64,
    label: &str,
) -> Result<()> {
    area.fill(&WHITE).map_err(pe)?;
    let hi = if hi > lo { hi } else { lo + 1.0 };
    let mut c = ChartBuilder::on(area)
        .margin_top(60)
        .margin_bottom(57)
        .margin_right(8)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(pe)?;
    c.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(label)
        .y_label_formatter(&|v| format!("{v:.3}"))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(pe)?;
    let n = 200;
    c.draw_series((0..n).map(|k| {
        let (a, b) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
        Rectangle::new(
            [(0.0, lo + a * (hi - lo)), (1.0, lo + b * (hi - lo))],
            ramp((a + b) / 2.0).filled(),
        )
    }))
    .map_err(pe)?;
    Ok(())
}

fn cell_map<D: Dim>(
    w: &World<D>,
    tunnel: Option<&Tunnel>,
    run: &crate::fluid::FluidRun,
    values: &[f64],
    title: &str,
    path: &Path,
    log: bool,
) -> Result<()> {
    font();
    let mesh = run.coupler.backend.mesh();
    let tr = |v: f64| if log { v.max(1e-300).log10() } else { v };
    let lo = values.iter().cloned().map(tr).fold(f64::INFINITY, f64::min);
    let hi = values.iter().cloned().map(tr).fold(f64::NEG_INFINITY, f64::max);
    let span = if hi > lo { hi - lo } else { 1.0 };
    let ext = {
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in &mesh.points {
            x0 = x0.min(p.x);
            x1 = x1.max(p.x);
            y0 = y0.min(p.y);
            y1 = y1.max(p.y);
        }
        (x0, x1, y0, y1)
    };
    let whole = BitMapBackend::new(path, (SIZE + BAR, SIZE)).into_drawing_area();
    let (root, bar) = whole.split_horizontally(SIZE);
    colour_bar(
        &bar,
        lo,
        hi,
        &if log {
            format!("log10 {title}")
        } else {
            title.to_string()
        },
    )?;
    let mut c = map_chart(&root, &format!("{title}{}", stamp(w)), ext)?;
    for (k, verts) in mesh.cell_vertices.iter().enumerate() {
        let pts: Vec<(f64, f64)> = verts.iter().map(|&v| (mesh.points[v].x, mesh.points[v].y)).collect();
        let col = ramp((tr(values[k]) - lo) / span);
        c.draw_series(std::iter::once(Polygon::new(pts, col.filled())))
            .map_err(pe)?;
    }
    draw_tunnel(&mut c, tunnel)?;
    for m in &run.coupler.monitors {
        c.draw_series(std::iter::once(Cross::new((m.x, m.y), 8, BLACK.stroke_width(2))))
            .map_err(pe)?;
    }
    whole.present().map_err(pe)?;
    Ok(())
}

/// Maps of the seepage: head (with the monitor points), hydraulic conductivity (log), porosity and damage.
pub fn fluid_maps<D: Dim>(
    w: &World<D>,
    tunnel: Option<&Tunnel>,
    run: &crate::fluid::FluidRun,
    dir: &Path,
) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let head = run.coupler.backend.head();
    cell_map(w, tunnel, run, &head, "Head (m)", &dir.join("head_map.png"), false)?;
    let f = &run.coupler.fields;
    if !run.coupler.conductivity.is_empty() {
        cell_map(
            w,
            tunnel,
            run,
            &run.coupler.conductivity,
            "Hydraulic conductivity (m/s)",
            &dir.join("conductivity_map.png"),
            true,
        )?;
        cell_map(
            w,
            tunnel,
            run,
            &f.porosity,
            "Porosity",
            &dir.join("porosity_map.png"),
            false,
        )?;
        cell_map(
            w,
            tunnel,
            run,
            &f.damage,
            "Damage D",
            &dir.join("damage_map.png"),
            false,
        )?;
    }
    let q: Vec<f64> = run.coupler.backend.darcy_velocity().iter().map(|v| v.norm()).collect();
    cell_map(
        w,
        tunnel,
        run,
        &q,
        "Seepage (Darcy) velocity (m/s)",
        &dir.join("velocity_map.png"),
        true,
    )?;
    let fl = &run.coupler.settings.fluid;
    let fs: Vec<f64> = run
        .coupler
        .backend
        .gradient()
        .iter()
        .map(|g| g.norm() * fl.density * fl.gravity)
        .collect();
    cell_map(
        w,
        tunnel,
        run,
        &fs,
        "Seepage force per unit volume (N/m³)",
        &dir.join("seepage_force_map.png"),
        true,
    )?;
    Ok(())
}

/// One panel of the history figure: its title, y label, whether the axis is logarithmic, and its curves as
/// (column name, legend) pairs; a panel whose columns are all absent or empty is left out.
type Panel = (&'static str, &'static str, bool, Vec<(String, String)>);

/// A panel with its curves' points.
type DrawnPanel = (Panel, Vec<Vec<(f64, f64)>>);

/// `timeseries.png`: the run's history against cycle, as PFC's history plots give it — the cracks (tensile,
/// shear), the unbalanced ratio, the servo walls' stresses, and with a fluid the head at each monitor and the
/// tunnel inflow. Read from the run's `timeseries.csv` text; empty cells (a column before its quantity exists)
/// are skipped.
pub fn history(csv: &str, path: &Path) -> Result<()> {
    font();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let Some(cyc) = header.iter().position(|h| *h == "cycle") else {
        return Ok(());
    };
    let drawn = history_drawn_panels(&header, &rows, cyc);
    if drawn.is_empty() {
        return Ok(());
    }
    let root = BitMapBackend::new(path, (SIZE, 260 * drawn.len() as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let areas = root.split_evenly((drawn.len(), 1));
    // one cycle axis for every panel, so that the panels line up as PFC's history plots do
    let cycles = rows.iter().filter_map(|r| r.get(cyc)?.parse::<f64>().ok());
    let (x0, x1) = cycles.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let x1 = if x1 > x0 { x1 } else { x0 + 1.0 };
    for (area, panel) in areas.iter().zip(&drawn) {
        draw_history_panel(area, (x0, x1), panel)?;
    }
    root.present().map_err(pe)?;
    Ok(())
}

/// The history figure's panels, in order, from the CSV header: a wall's stress and a monitor's head for each such
/// column.
fn history_panels(header: &[&str]) -> Vec<Panel> {
    let walls: Vec<(String, String)> = header
        .iter()
        .filter_map(|h| h.strip_suffix("_stress_Pa"))
        .map(|w| (format!("{w}_stress_Pa"), w.to_string()))
        .collect();
    let monitors: Vec<(String, String)> = header
        .iter()
        .filter(|h| h.starts_with("monitor") && h.ends_with("_head_m"))
        .map(|h| (h.to_string(), h.trim_end_matches("_head_m").to_string()))
        .collect();
    vec![
        (
            "Cracks",
            "count",
            false,
            vec![
                ("cracks_tensile".into(), "tensile".into()),
                ("cracks_shear".into(), "shear".into()),
            ],
        ),
        (
            "Unbalanced-force ratio",
            "ratio (log10)",
            true,
            vec![("unbalanced_ratio".into(), "ratio".into())],
        ),
        ("Wall stresses", "MPa", false, walls),
        ("Head at the monitor points", "m", false, monitors),
        (
            "Tunnel inflow",
            "m³/s per m",
            false,
            vec![("tunnel_inflow_m3_per_s".into(), "inflow".into())],
        ),
    ]
}

/// The column `name` against the cycle column `cyc`, times `scale`; unparsable cells and an absent column give no
/// points.
fn history_series(header: &[&str], rows: &[Vec<&str>], cyc: usize, name: &str, scale: f64) -> Vec<(f64, f64)> {
    let Some(k) = header.iter().position(|h| *h == name) else {
        return vec![];
    };
    rows.iter()
        .filter_map(|r| Some((r.get(cyc)?.parse::<f64>().ok()?, r.get(k)?.parse::<f64>().ok()? * scale)))
        // an unbalanced ratio of `inf` (no contact force yet) has no place on an axis: an infinite range made
        // the axis' mesh lines endless
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect()
}

/// The panels with their curves' points (log10 of the positive values on a logarithmic panel), leaving out a panel
/// with no point.
fn history_drawn_panels(header: &[&str], rows: &[Vec<&str>], cyc: usize) -> Vec<DrawnPanel> {
    let scale_of = |title: &str| if title == "Wall stresses" { 1e-6 } else { 1.0 };
    history_panels(header)
        .into_iter()
        .map(|p| {
            let data: Vec<Vec<(f64, f64)>> =
                p.3.iter()
                    .map(|(c, _)| {
                        let s = history_series(header, rows, cyc, c, scale_of(p.0));
                        if p.2 {
                            s.into_iter()
                                .filter(|v| v.1 > 0.0)
                                .map(|(x, y)| (x, y.log10()))
                                .collect()
                        } else {
                            s
                        }
                    })
                    .collect();
            (p, data)
        })
        .filter(|(_, d)| d.iter().any(|s| !s.is_empty()))
        .collect()
}

/// One history panel on `area`: its curves against the shared cycle range `(x0, x1)`, with a legend.
fn draw_history_panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    (x0, x1): (f64, f64),
    ((title, unit, _, curves), data): &DrawnPanel,
) -> Result<()> {
    let palette = [
        RGBColor(200, 40, 40),
        RGBColor(40, 70, 200),
        RGBColor(30, 140, 60),
        RGBColor(150, 90, 20),
    ];
    let pts = data.iter().flatten();
    let (y0, y1) = pts.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let pad = if y1 > y0 {
        0.05 * (y1 - y0)
    } else {
        0.5 * y0.abs().max(1.0)
    };
    let mut c = ChartBuilder::on(area)
        .caption(*title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(35)
        .y_label_area_size(75)
        .build_cartesian_2d(x0..x1, y0 - pad..y1 + pad)
        .map_err(pe)?;
    c.configure_mesh()
        .x_desc("cycle")
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_desc(*unit)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(pe)?;
    for (k, (s, (_, legend))) in data.iter().zip(curves).enumerate() {
        let color = palette[k % palette.len()];
        c.draw_series(LineSeries::new(s.iter().copied(), color.stroke_width(2)))
            .map_err(pe)?
            .label(legend.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(pe)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    /// A run whose unbalanced ratio is `inf` in its first rows (spheres falling, no contact yet: the peers' settling
    /// benchmarks) drew its history forever: the infinite values are left out and the figure is written.
    #[test]
    fn a_history_with_an_infinite_unbalanced_ratio_is_drawn() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("timeseries.png");
        let csv = "cycle,time_s,unbalanced_ratio,cracks_tensile,cracks_shear\n0,0,inf,0,0\n100,1e-3,inf,0,0\n\
                   200,2e-3,0.5,0,0\n300,3e-3,0.01,1,0\n";
        super::history(csv, &path).unwrap();
        assert_eq!(&std::fs::read(&path).unwrap()[1..4], b"PNG");
        // only infinite values: the ratio panel is left out, the cracks panel drawn
        let csv = "cycle,unbalanced_ratio,cracks_tensile\n0,inf,0\n100,inf,0\n";
        super::history(csv, &path).unwrap();
        assert_eq!(&std::fs::read(&path).unwrap()[1..4], b"PNG");
    }
}

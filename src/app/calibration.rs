//! Laboratory calibration tests on a bonded specimen, as PFC users run them before a study (Potyondy & Cundall
//! 2004; Itasca's material-modeling support package): the unconfined (uniaxial) compression test and the
//! Brazilian test, both 2D with PFC2D's unit thickness t = 1 m.
//!
//! The stages of a scenario make and load the specimen (seating, bonds, `remove_walls`, `wall_velocity` on the
//! platens `ymin`/`ymax`; a Brazilian disc is cut from a compacted box with `carve`). This module measures the
//! named loading stage, ends it after the peak and reduces the curve:
//!
//! - platen force F: the mean of the two platens' compressive normal forces (N per metre of thickness);
//! - uniaxial: axial stress σ_a = F / (W₀·t), W₀ the specimen's width (particle extent in x) when loading starts;
//!   axial strain ε_a = (H₀ − H)/H₀ from the platen separation H; lateral strain ε_l (extension positive) from
//!   the particle displacements: the least-squares slope ∂u_x/∂x of the x-displacements since loading started
//!   against the starting x, over the particles in the middle half of the height (away from the platens' end
//!   effects). On the coarse quick specimen this is steadier than gauge particles at the sides (the mean x of
//!   the ~17 side particles on each side changed ν by 16 % between two loading rates that left UCS and E within
//!   0.5 %);
//! - UCS = the peak of σ_a; Young's modulus at 50 % of the peak, tangent (least-squares slope of σ_a against
//!   ε_a over the rising branch between 40 and 60 % of the peak) and secant ((σ₅₀ − σ₀)/ε_a,₅₀ from the start of
//!   loading); Poisson's ratio the same two ways from ε_l against ε_a;
//! - Brazilian: σ_t = 2 F_peak/(π D t), D the disc's diameter (particle extent in x when loading starts).
//!
//! Crack counts are those since the loading stage started, at the peak and at the end.

use crate::app::figures::{font, pe, SIZE};
use crate::dem::math::{Dim, VecN};
use crate::dem::world::World;
use anyhow::Result;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Samples of the loading curve are taken every this many cycles.
pub const SAMPLE_EVERY: u64 = 10;

/// PFC2D's out-of-plane thickness of discs (m).
pub const THICKNESS: f64 = 1.0;

#[derive(Copy, Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Test {
    Uniaxial,
    Brazilian,
}

/// The `[calibration]` table of a scenario.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationSpec {
    pub test: Test,
    /// The loading stage: measurement starts with it, and it ends after the peak.
    pub stage: String,
    /// The loading stage ends once the platen stress has fallen to this fraction of its peak (after at least one
    /// crack since loading started).
    #[serde(default = "default_post_peak")]
    pub post_peak: f64,
}
fn default_post_peak() -> f64 {
    0.8
}

/// One point of the loading curve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub cycle: u64,
    /// Platen displacement (closure of the platens since loading started, m).
    pub closure: f64,
    pub axial_strain: f64,
    pub lateral_strain: f64,
    /// Mean platen force (N per metre of thickness).
    pub force: f64,
    /// σ_a (uniaxial) or 2F/(πDt) (Brazilian), Pa.
    pub stress: f64,
    /// Cracks since loading started: tensile, shear.
    pub cracks: [u64; 2],
}

/// The measurement state, kept in checkpoints.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CalibState {
    pub started: bool,
    pub start_cycle: u64,
    pub h0: f64,
    /// Specimen width or disc diameter (particle extent in x) at the start of loading (m).
    pub w0: f64,
    /// The particles of the lateral-strain fit (middle half of the height) and their x when loading started.
    pub gauge_ids: Vec<u32>,
    pub gauge_x0: Vec<f64>,
    pub cracks0: [u64; 2],
    pub samples: Vec<Sample>,
    /// The running peak of the stress (Pa).
    pub peak: f64,
}

fn platens<D: Dim>(w: &World<D>) -> Option<(&crate::dem::walls::Wall<D>, &crate::dem::walls::Wall<D>)> {
    let lo = w.walls.iter().find(|x| x.name == "ymin")?;
    let hi = w.walls.iter().find(|x| x.name == "ymax")?;
    Some((lo, hi))
}

/// ∂u_x/∂x: the least-squares slope of the gauge particles' x-displacements against their starting x.
fn lateral_strain<D: Dim>(w: &World<D>, ids: &[u32], x0: &[f64]) -> f64 {
    let p = &w.particles;
    let (mut xs, mut us) = (Vec::with_capacity(ids.len()), Vec::with_capacity(ids.len()));
    for (id, &x) in ids.iter().zip(x0) {
        if let Some(a) = p.index_of(*id) {
            xs.push(x);
            us.push(p.pos[a].get(0) - x);
        }
    }
    slope(&xs, &us).unwrap_or(0.0)
}

impl CalibState {
    /// Start measuring: reference platen separation, width, gauge particles.
    pub fn begin<D: Dim>(&mut self, w: &World<D>) {
        let (lo, hi) = platens(w).expect("validated: platens ymin and ymax");
        let p = &w.particles;
        let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
        for (x, r) in p.pos.iter().zip(&p.radius) {
            x0 = x0.min(x.get(0) - r);
            x1 = x1.max(x.get(0) + r);
        }
        let (y0, y1) = (lo.point.get(1), hi.point.get(1));
        let (mut ids, mut xs) = (vec![], vec![]);
        for a in 0..p.len() {
            if (p.pos[a].get(1) - 0.5 * (y0 + y1)).abs() < 0.25 * (y1 - y0) {
                ids.push(p.id[a]);
                xs.push(p.pos[a].get(0));
            }
        }
        *self = CalibState {
            started: true,
            start_cycle: w.cycle,
            h0: y1 - y0,
            w0: x1 - x0,
            gauge_ids: ids,
            gauge_x0: xs,
            cracks0: w.broken,
            samples: vec![],
            peak: f64::NEG_INFINITY,
        };
    }

    /// The curve's point now.
    pub fn sample<D: Dim>(&self, spec: &CalibrationSpec, w: &World<D>) -> Sample {
        let (lo, hi) = platens(w).expect("validated: platens ymin and ymax");
        let h = hi.point.get(1) - lo.point.get(1);
        let f_lo = -lo.force.dot(&lo.normal);
        let f_hi = -hi.force.dot(&hi.normal);
        let force = 0.5 * (f_lo + f_hi);
        let lateral = if spec.test == Test::Uniaxial {
            lateral_strain(w, &self.gauge_ids, &self.gauge_x0)
        } else {
            0.0
        };
        let stress = match spec.test {
            Test::Uniaxial => force / (self.w0 * THICKNESS),
            Test::Brazilian => brazilian_stress(force, self.w0),
        };
        Sample {
            cycle: w.cycle,
            closure: self.h0 - h,
            axial_strain: (self.h0 - h) / self.h0,
            lateral_strain: lateral,
            force,
            stress,
            cracks: [w.broken[0] - self.cracks0[0], w.broken[1] - self.cracks0[1]],
        }
    }

    /// Record a sample (every `SAMPLE_EVERY` cycles of the loading stage) and say whether the stage may end:
    /// the stress has fallen to `post_peak` × peak and at least one crack has formed since loading started.
    pub fn step<D: Dim>(&mut self, spec: &CalibrationSpec, w: &World<D>) -> Option<String> {
        if !(w.cycle - self.start_cycle).is_multiple_of(SAMPLE_EVERY) {
            return None;
        }
        let s = self.sample(spec, w);
        self.samples.push(s);
        self.peak = self.peak.max(s.stress);
        (s.cracks[0] + s.cracks[1] > 0 && past_peak(s.stress, self.peak, spec.post_peak)).then(|| {
            format!(
                "post-peak: stress {:.4e} Pa ≤ {} × peak {:.4e} Pa",
                s.stress, spec.post_peak, self.peak
            )
        })
    }
}

/// The index of the peak of a curve (its first maximum); None for an empty curve.
pub fn peak(stress: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (k, &s) in stress.iter().enumerate() {
        if best.map(|b| s > stress[b]).unwrap_or(true) {
            best = Some(k);
        }
    }
    best
}

/// Whether a curve at `now` has fallen to `fraction` of its peak `peak` (> 0).
pub fn past_peak(now: f64, peak: f64, fraction: f64) -> bool {
    peak > 0.0 && now <= fraction * peak
}

/// PFC2D's Brazilian tensile stress of a disc of diameter `d` (m) under a diametral force `f` (N per metre of
/// thickness): σ_t = 2F/(πDt), t = 1 m.
pub fn brazilian_stress(f: f64, d: f64) -> f64 {
    2.0 * f / (std::f64::consts::PI * d * THICKNESS)
}

/// Least-squares slope of y on x.
fn slope(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The figures of a uniaxial compression test.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Uniaxial {
    /// Peak axial stress (Pa).
    pub ucs_pa: f64,
    pub axial_strain_at_peak: f64,
    pub peak_cycle: u64,
    /// Tangent modulus at 50 % of the peak: slope of σ_a(ε_a) between 40 and 60 % of the peak (Pa).
    pub young_modulus_tangent_pa: Option<f64>,
    /// Secant modulus from the start of loading to 50 % of the peak: (σ₅₀ − σ₀)/ε_a,₅₀ (Pa).
    pub young_modulus_secant_pa: Option<f64>,
    /// Tangent Poisson's ratio dε_l/dε_a between 40 and 60 % of the peak.
    pub poisson_ratio_tangent: Option<f64>,
    /// Secant Poisson's ratio ε_l,₅₀/ε_a,₅₀.
    pub poisson_ratio_secant: Option<f64>,
    pub cracks_tensile_at_peak: u64,
    pub cracks_shear_at_peak: u64,
}

/// The figures of a Brazilian test.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Brazilian {
    /// Peak platen force (N per metre of thickness).
    pub peak_force_n_per_m: f64,
    /// σ_t = 2 F_peak/(π D t) (Pa).
    pub tensile_strength_pa: f64,
    pub platen_closure_at_peak_m: f64,
    pub peak_cycle: u64,
    pub cracks_tensile_at_peak: u64,
    pub cracks_shear_at_peak: u64,
}

/// The 50 %-of-peak point of the rising branch, interpolated: (ε_a, ε_l, σ).
fn at_half(samples: &[Sample], k: usize) -> Option<(f64, f64, f64)> {
    let target = 0.5 * samples[k].stress;
    let j = samples[..=k].iter().position(|s| s.stress >= target)?;
    if j == 0 {
        let s = samples[0];
        return Some((s.axial_strain, s.lateral_strain, s.stress));
    }
    let (a, b) = (samples[j - 1], samples[j]);
    let t = (target - a.stress) / (b.stress - a.stress);
    let lerp = |u: f64, v: f64| u + t * (v - u);
    Some((
        lerp(a.axial_strain, b.axial_strain),
        lerp(a.lateral_strain, b.lateral_strain),
        target,
    ))
}

/// Reduce a uniaxial loading curve (see the module's head for the definitions).
pub fn uniaxial(samples: &[Sample]) -> Option<Uniaxial> {
    let stress: Vec<f64> = samples.iter().map(|s| s.stress).collect();
    let k = peak(&stress)?;
    let p = samples[k];
    let window: Vec<&Sample> = samples[..=k]
        .iter()
        .filter(|s| s.stress >= 0.4 * p.stress && s.stress <= 0.6 * p.stress)
        .collect();
    let ea: Vec<f64> = window.iter().map(|s| s.axial_strain).collect();
    let el: Vec<f64> = window.iter().map(|s| s.lateral_strain).collect();
    let sa: Vec<f64> = window.iter().map(|s| s.stress).collect();
    let half = at_half(samples, k);
    let s0 = samples[0].stress;
    Some(Uniaxial {
        ucs_pa: p.stress,
        axial_strain_at_peak: p.axial_strain,
        peak_cycle: p.cycle,
        young_modulus_tangent_pa: slope(&ea, &sa),
        young_modulus_secant_pa: half.and_then(|(e, _, s)| (e > 0.0).then(|| (s - s0) / e)),
        poisson_ratio_tangent: slope(&ea, &el),
        poisson_ratio_secant: half.and_then(|(e, l, _)| (e > 0.0).then(|| l / e)),
        cracks_tensile_at_peak: p.cracks[0],
        cracks_shear_at_peak: p.cracks[1],
    })
}

/// Reduce a Brazilian loading curve.
pub fn brazilian(samples: &[Sample], diameter: f64) -> Option<Brazilian> {
    let force: Vec<f64> = samples.iter().map(|s| s.force).collect();
    let k = peak(&force)?;
    let p = samples[k];
    Some(Brazilian {
        peak_force_n_per_m: p.force,
        tensile_strength_pa: brazilian_stress(p.force, diameter),
        platen_closure_at_peak_m: p.closure,
        peak_cycle: p.cycle,
        cracks_tensile_at_peak: p.cracks[0],
        cracks_shear_at_peak: p.cracks[1],
    })
}

/// The calibration block of `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationSummary {
    pub test: Test,
    pub stage: String,
    /// Specimen width (uniaxial) or disc diameter (Brazilian), and height (platen separation) when loading
    /// started (m); thickness 1 m (PFC2D).
    pub width_m: f64,
    pub height_m: f64,
    pub thickness_m: f64,
    /// The platens' closing speed (sum of both platens' speeds, m/s) and the nominal strain rate (1/s).
    pub platen_closing_speed_m_per_s: f64,
    pub strain_rate_per_s: f64,
    /// Particles of the lateral-strain fit.
    pub gauge_particles: usize,
    pub samples: usize,
    pub cracks_tensile_end: u64,
    pub cracks_shear_end: u64,
    pub uniaxial: Option<Uniaxial>,
    pub brazilian: Option<Brazilian>,
    pub definitions: &'static str,
}

pub fn summary(spec: &CalibrationSpec, st: &CalibState, closing_speed: f64) -> CalibrationSummary {
    let last = st.samples.last().copied().unwrap_or_default();
    CalibrationSummary {
        test: spec.test,
        stage: spec.stage.clone(),
        width_m: st.w0,
        height_m: st.h0,
        thickness_m: THICKNESS,
        platen_closing_speed_m_per_s: closing_speed,
        strain_rate_per_s: closing_speed / st.h0.max(1e-300),
        gauge_particles: st.gauge_ids.len(),
        samples: st.samples.len(),
        cracks_tensile_end: last.cracks[0],
        cracks_shear_end: last.cracks[1],
        uniaxial: (spec.test == Test::Uniaxial).then(|| uniaxial(&st.samples)).flatten(),
        brazilian: (spec.test == Test::Brazilian)
            .then(|| brazilian(&st.samples, st.w0))
            .flatten(),
        definitions: match spec.test {
            Test::Uniaxial => {
                "σ_a = mean platen force / (W0 · 1 m); ε_a = platen closure / H0; ε_l = least-squares ∂u_x/∂x of the \
                 particles in the middle half of the height; E and ν tangent: least-squares slopes between 40 and 60 % of \
                 the peak on the rising branch; secant: from the start of loading to 50 % of the peak; cracks \
                 since loading started"
            }
            Test::Brazilian => {
                "σ_t = 2 F_peak / (π D t), F = mean platen force per metre, D = disc diameter, t = 1 m (PFC2D); \
                 cracks since loading started"
            }
        },
    }
}

/// Time-series columns of a calibration run.
pub fn header() -> Vec<String> {
    [
        "platen_closure_m",
        "axial_strain",
        "lateral_strain",
        "platen_force_N",
        "calib_stress_Pa",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// The current point of the curve (empty cells before loading starts).
pub fn row<D: Dim>(spec: &CalibrationSpec, st: &CalibState, w: &World<D>) -> Vec<String> {
    match st.started.then(|| st.sample(spec, w)) {
        Some(s) => vec![
            format!("{:.9e}", s.closure),
            format!("{:.9e}", s.axial_strain),
            format!("{:.9e}", s.lateral_strain),
            format!("{:.9e}", s.force),
            format!("{:.9e}", s.stress),
        ],
        _ => vec![String::new(); 5],
    }
}

type Curve = (Vec<(f64, f64)>, RGBColor, &'static str);

/// A calibration figure before it is drawn: its file name, title, x and y labels, and curves.
type CurveFigure = (&'static str, String, &'static str, &'static str, Vec<Curve>);

/// The loading curve of a calibration test: `stress_strain.png` (uniaxial: σ_a against ε_a and against the
/// lateral strain, drawn to the left as −ε_l, with the peak and the tangent modulus at 50 %) or
/// `force_displacement.png` (Brazilian: platen force against platen closure, with the peak).
pub fn calibration_curve(spec: &CalibrationSpec, st: &CalibState, dir: &Path) -> Result<()> {
    if st.samples.len() < 2 {
        return Ok(());
    }
    font();
    std::fs::create_dir_all(dir)?;
    let s = &st.samples;
    let (name, title, xd, yd, curves) = match spec.test {
        Test::Uniaxial => uniaxial_figure(s),
        Test::Brazilian => brazilian_figure(s, st.w0),
    };
    draw_curves(&dir.join(name), title, (xd, yd), curves)
}

/// The uniaxial test's figure: σ_a against ε_a and against −ε_l, with the tangent modulus at 50 % where measured.
fn uniaxial_figure(s: &[Sample]) -> CurveFigure {
    let u = crate::app::calibration::uniaxial(s);
    let title = match &u {
        Some(u) => format!(
            "Uniaxial: UCS {:.2} MPa, E50 (tangent) {:.2} GPa, ν50 {:.3}",
            u.ucs_pa / 1e6,
            u.young_modulus_tangent_pa.unwrap_or(f64::NAN) / 1e9,
            u.poisson_ratio_tangent.unwrap_or(f64::NAN)
        ),
        None => "Uniaxial compression".into(),
    };
    let mut curves = vec![
        (
            s.iter().map(|p| (100.0 * p.axial_strain, p.stress / 1e6)).collect(),
            BLACK,
            "axial strain",
        ),
        (
            s.iter().map(|p| (-100.0 * p.lateral_strain, p.stress / 1e6)).collect(),
            BLUE,
            "lateral strain (−ε_l)",
        ),
    ];
    if let Some((e, top)) = u.as_ref().and_then(|u| Some((u.young_modulus_tangent_pa?, u.ucs_pa))) {
        curves.push((
            vec![(0.0, s[0].stress / 1e6), (100.0 * (top - s[0].stress) / e, top / 1e6)],
            RED,
            "tangent modulus at 50 %",
        ));
    }
    ("stress_strain.png", title, "strain (%)", "axial stress (MPa)", curves)
}

/// The Brazilian test's figure: the platen force against the platen closure (`w0` the specimen's diameter).
fn brazilian_figure(s: &[Sample], w0: f64) -> CurveFigure {
    let b = crate::app::calibration::brazilian(s, w0);
    let title = match &b {
        Some(b) => format!(
            "Brazilian: peak {:.1} kN/m, σt = 2F/(πDt) = {:.3} MPa",
            b.peak_force_n_per_m / 1e3,
            b.tensile_strength_pa / 1e6
        ),
        None => "Brazilian test".into(),
    };
    let curves = vec![(
        s.iter().map(|p| (1e3 * p.closure, p.force / 1e3)).collect(),
        BLACK,
        "platen force",
    )];
    (
        "force_displacement.png",
        title,
        "platen closure (mm)",
        "force (kN per m)",
        curves,
    )
}

/// Draw `curves` to `path` under `title`, with the (x, y) axis labels `xd`, `yd` and a legend.
fn draw_curves(path: &Path, title: String, (xd, yd): (&str, &str), curves: Vec<Curve>) -> Result<()> {
    let (mut x0, mut x1, mut y1) = (0.0f64, 0.0f64, 0.0f64);
    for (pts, _, _) in &curves {
        for &(x, y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
    }
    let pad = 0.05 * (x1 - x0).max(1e-12);
    let root = BitMapBackend::new(path, (SIZE, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(x0 - pad..x1 + pad, 0.0..1.1 * y1.max(1e-12))
        .map_err(pe)?;
    c.configure_mesh()
        .x_desc(xd)
        .y_desc(yd)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(pe)?;
    for (pts, color, label) in curves {
        c.draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(pe)?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(pe)?;
    root.present().map_err(pe)?;
    Ok(())
}

/// The calibration fix: a uniaxial or Brazilian test's measurement during its loading stage.
pub struct Calibration {
    spec: CalibrationSpec,
    /// The platens' closing speed in the loading stage (m/s), for the summary.
    closing_speed: f64,
    pub state: CalibState,
}

impl Calibration {
    pub const NAME: &'static str = "calibration";

    pub fn new(spec: CalibrationSpec, closing_speed: f64) -> Self {
        Self {
            spec,
            closing_speed,
            state: CalibState::default(),
        }
    }

    /// The test's results (None before its loading stage started).
    pub fn summary(&self) -> Option<CalibrationSummary> {
        self.state
            .started
            .then(|| summary(&self.spec, &self.state, self.closing_speed))
    }
}

impl<D: Dim> crate::dem::fix::Fix<D> for Calibration {
    fn name(&self) -> &'static str {
        Self::NAME
    }

    fn start_stage(&mut self, ctx: &mut crate::dem::fix::FixCtx<D>) -> anyhow::Result<()> {
        if ctx.stage.name == self.spec.stage {
            self.state.begin(ctx.world);
            (ctx.log)(format!(
                "stage {}: {:?} test starts: width {:.4e} m, height {:.4e} m, {} particles in the lateral-strain fit",
                ctx.stage.name,
                self.spec.test,
                self.state.w0,
                self.state.h0,
                self.state.gauge_ids.len()
            ));
        }
        Ok(())
    }

    fn post_cycle(&mut self, ctx: &mut crate::dem::fix::FixCtx<D>) -> Option<String> {
        (ctx.stage.name == self.spec.stage)
            .then(|| self.state.step(&self.spec, ctx.world))
            .flatten()
    }

    fn columns(&self) -> Vec<String> {
        header()
    }

    fn row(&self, w: &World<D>) -> Vec<String> {
        row(&self.spec, &self.state, w)
    }

    fn write_figures(&self, _w: &World<D>, dir: &std::path::Path) -> anyhow::Result<()> {
        calibration_curve(&self.spec, &self.state, dir)
    }

    fn write_restart(&self) -> anyhow::Result<Vec<u8>> {
        Ok(bincode::serialize(&self.state)?)
    }

    fn read_restart(&mut self, bytes: &[u8], _w: &mut World<D>) -> anyhow::Result<()> {
        self.state = bincode::deserialize(bytes)?;
        Ok(())
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

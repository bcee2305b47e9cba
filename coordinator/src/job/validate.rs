//! Validation of parsed jobs: ranges, cross-field consistency and the parameters each model
//! may fit; every error is (field, reason).

use super::*;
use lvcal_core::calibration::parameter::{Param, PRESSURE_OFFSET};
use lvcal_core::model::parameters::Named;

/// The most samples a synthesised recording may have.
const MAX_SAMPLES: f64 = 1e6;

pub(super) fn validate(job: &Job) -> Result<(), (String, String)> {
    match job {
        Job::Cantilever(c) => {
            validate_beam(&c.beam, "beam")?;
            for (k, r) in c.refinements.iter().enumerate() {
                if r.iter().any(|&n| n < 2) {
                    return Err((
                        format!("refinements[{k}]"),
                        format!("{r:?}: need at least 2 particles per direction"),
                    ));
                }
            }
            if !c.reference_tip_deflection_m.is_empty()
                && c.reference_tip_deflection_m.len() != c.beam.tractions_pa.len()
            {
                return Err(("reference_tip_deflection_m".into(), "needs one value per traction".into()));
            }
            Ok(())
        }
        Job::Calibrate(c) => {
            let allowed: fn(Param) -> bool = match (&c.model, &c.data) {
                (
                    CalibrationModel::Beam(b),
                    DataSpec { tip_deflection_m: Some(d), filling: None, recording: None, .. },
                ) => {
                    validate_beam(b, "beam")?;
                    if d.len() != b.tractions_pa.len() {
                        return Err((
                            "data.tip_deflection_m".into(),
                            format!("{} values for {} tractions", d.len(), b.tractions_pa.len()),
                        ));
                    }
                    if d.iter().any(|v| !v.is_finite() || *v == 0.0) {
                        return Err((
                            "data.tip_deflection_m".into(),
                            "values must be finite and non-zero (weights are 1/d²)".into(),
                        ));
                    }
                    |p| p.beam().is_some()
                }
                (
                    CalibrationModel::Ventricle(lv),
                    DataSpec { filling: Some(f), tip_deflection_m: None, recording: None, .. },
                ) => {
                    lv.validate().map_err(|e| ("ventricle".to_string(), e.to_string()))?;
                    if f.is_empty()
                        || f.iter()
                            .any(|p| !(p.pressure_kpa.is_finite() && p.volume_mm3 > 0.0 && p.volume_mm3.is_finite()))
                    {
                        return Err((
                            "data.filling".into(),
                            "needs points with finite pressure_kPa and positive, finite volume_mm3".into(),
                        ));
                    }
                    if f.windows(2).any(|w| w[1].pressure_kpa <= w[0].pressure_kpa) {
                        return Err(("data.filling".into(), "pressures must be strictly ascending".into()));
                    }
                    validate_filling_offset(c, f[0].pressure_kpa)?;
                    Param::in_filling
                }
                (
                    CalibrationModel::Ventricle(lv),
                    DataSpec { recording: Some(_), tip_deflection_m: None, filling: None, .. },
                ) => {
                    lv.validate().map_err(|e| ("ventricle".to_string(), e.to_string()))?;
                    validate_beat_data(c)?;
                    Param::in_beat
                }
                (CalibrationModel::Beam(_), _) => {
                    return Err(("data".into(), "a beam is fitted to `tip_deflection_m` only".into()))
                }
                (CalibrationModel::Ventricle(_), _) => {
                    return Err(("data".into(), "a ventricle is fitted to one of `filling` or `recording`".into()))
                }
            };
            if c.parameters.is_empty() {
                return Err(("parameters".into(), "at least one parameter to calibrate is needed".into()));
            }
            for (k, p) in c.parameters.iter().enumerate() {
                let field = |f: &str| format!("parameters[{k}].{f}");
                if !allowed(p.name) {
                    let known: Vec<&str> = Param::all().into_iter().filter(|p| allowed(*p)).map(Param::name).collect();
                    return Err((
                        field("name"),
                        format!("`{}` is not a parameter of this model; one of {known:?}", p.name),
                    ));
                }
                if c.parameters[..k].iter().any(|q| q.name == p.name) {
                    return Err((field("name"), format!("`{}` is listed twice", p.name)));
                }
                lvcal_core::calibration::optim::check_bounds(p.start, p.lower, p.upper, true)
                    .map_err(|e| (field(&e.field), e.reason))?;
            }
            c.optimiser.validate().map_err(|e| ("optimiser".into(), e.to_string()))
        }
        Job::Simulate(s) => validate_simulate(s),
        // Read and checked (traces, and each stage) as the job is parsed.
        Job::Import(_) | Job::Subject(_) => Ok(()),
        Job::Diagnose(d) => {
            validate(&Job::Calibrate(d.calibrate.clone()))?;
            let rec = d
                .calibrate
                .recording
                .as_ref()
                .ok_or_else(|| ("data.recording".to_string(), "a diagnosis needs a recorded beat".to_string()))?;
            if rec.phase.is_none() {
                return Err((
                    "data.recording".into(),
                    "a diagnosis needs the recording's `phase` column (the noise is estimated within phases)".into(),
                ));
            }
            if d.calibrate.data.compare.is_some_and(|c| c != Comparison::Series) {
                return Err(("data.compare".into(), "a diagnosis compares the series".into()));
            }
            Ok(())
        }
        Job::Synthesize(s) => {
            let (ids, values): (Vec<_>, Vec<f64>) = s.truth.iter().copied().unzip();
            s.model.with_parameters(&ids, &values).map_err(|e| ("truth".to_string(), e.to_string()))?;
            if let Some((bad, _)) = s.effects.iter().find(|(p, _)| p.heart().is_some_and(|h| ids.contains(&h))) {
                return Err(("effects".into(), format!("`{bad}`: an effect is a parameter not in `truth`")));
            }
            if !(s.interval_s.is_finite() && s.interval_s > 0.0) {
                return Err(("interval_s".into(), format!("{}: must be positive", s.interval_s)));
            }
            if let Some(d) = s.duration_s.filter(|d| !(d.is_finite() && *d > 0.0)) {
                return Err(("duration_s".into(), format!("{d}: must be positive")));
            }
            // Samples are bounded before any is made (10⁶ is hours of a 1 kHz recording).
            let span = s.duration_s.unwrap_or(s.model.cycle.max_time_s);
            if span / s.interval_s > MAX_SAMPLES {
                return Err((
                    "interval_s".into(),
                    format!("{} s over {span} s: more than {MAX_SAMPLES} samples", s.interval_s),
                ));
            }
            for (field, sd) in [("noise.pressure_kPa", s.noise.pressure_kpa), ("noise.volume_mm3", s.noise.volume_mm3)]
            {
                if !(sd.is_finite() && sd >= 0.0) {
                    return Err((field.into(), format!("{sd}: a standard deviation is finite and ≥ 0")));
                }
            }
            Ok(())
        }
        Job::Land2015(l) => {
            if !(1..=3).contains(&l.problem) {
                return Err((
                    "problem".into(),
                    format!("{}: 1 (beam), 2 (ellipsoid inflation) or 3 (inflation and contraction)", l.problem),
                ));
            }
            l.discretisation.validate().map_err(|e| ("discretisation".into(), e.to_string()))?;
            if l.bulk_kpa.is_empty() || l.bulk_kpa.iter().any(|k| !(k.is_finite() && *k > 0.0)) {
                return Err(("bulk_kpa".into(), "needs positive values".into()));
            }
            if l.bulk_kpa.windows(2).any(|w| w[1] <= w[0]) {
                return Err(("bulk_kpa".into(), format!("{:?}: the bulk moduli must increase", l.bulk_kpa)));
            }
            if l.load_steps == 0 {
                return Err(("load_steps".into(), "at least one step".into()));
            }
            Ok(())
        }
    }
}

fn validate_beat_data(c: &CalibrateJob) -> Result<(), (String, String)> {
    let rec = c.recording.as_ref().expect("read with the job");
    let compare = c.data.compare.unwrap_or(Comparison::Series);
    if compare != Comparison::Series {
        rec.landmarks().map_err(|e| ("data.compare".to_string(), format!("{e} (data.recording)")))?;
    }
    c.data.weights.validate().map_err(|e| (format!("data.weights.{}", e.field), e.reason))?;
    if let CalibrationModel::Ventricle(lv) = &c.model {
        lv.cycle.calibration_ready().map_err(|e| (e.field, e.reason))?;
    }
    if !c.family.is_empty() && compare != Comparison::Series {
        return Err(("data.compare".into(), "a multi-beat fit compares the series".into()));
    }
    for (k, (_, cycle)) in c.family.iter().enumerate() {
        cycle.validate().map_err(|e| (format!("family[{k}].{}", e.field), e.reason))?;
        cycle.calibration_ready().map_err(|e| (format!("family[{k}].{}", e.field), e.reason))?;
    }
    Ok(())
}

fn validate_simulate(s: &SimulateJob) -> Result<(), (String, String)> {
    s.model.validate().map_err(|e| ("model".to_string(), e.to_string()))?;
    let [nt, nl, nc] = s.model.ventricle.discretisation.particles;
    if nt < 2 || nl < 2 || nc < 3 {
        return Err((
            "model.discretisation.particles".into(),
            format!("[{nt}, {nl}, {nc}]: need ≥ 2 transmural, ≥ 2 rings, ≥ 3 around"),
        ));
    }
    let f = &s.filling;
    if !(f.end_diastolic_pressure_kpa.is_finite() && f.end_diastolic_pressure_kpa > 0.0) {
        return Err((
            "filling.end_diastolic_pressure_kpa".into(),
            format!("{}: must be positive", f.end_diastolic_pressure_kpa),
        ));
    }
    if f.steps == 0 {
        return Err(("filling.steps".into(), "at least one step".into()));
    }
    if let Some(k) = s.vtu_steps.iter().find(|&&k| k > f.steps) {
        return Err(("vtu_steps".into(), format!("step {k} beyond the {} filling steps", f.steps)));
    }
    Ok(())
}

fn validate_beam(b: &BeamSpec, at: &str) -> Result<(), (String, String)> {
    let field = |f: &str| format!("{at}.{f}");
    if b.size_m.iter().any(|&s| !(s.is_finite() && s > 0.0)) {
        return Err((field("size_m"), format!("{:?}: every edge must be positive", b.size_m)));
    }
    let m = lvcal_core::mechanics::material::StVenantKirchhoff {
        youngs_modulus: b.youngs_modulus_pa,
        poisson_ratio: b.poisson_ratio,
    };
    m.validate().map_err(|e| {
        (field(if e.name() == "youngs_modulus" { "youngs_modulus_pa" } else { "poisson_ratio" }), e.to_string())
    })?;
    if b.tractions_pa.is_empty() {
        return Err((field("tractions_pa"), "at least one load step is needed".into()));
    }
    if b.tractions_pa.iter().any(|t| !t.is_finite()) || b.tractions_pa.windows(2).any(|w| w[1] <= w[0]) {
        return Err((field("tractions_pa"), format!("{:?}: must be finite and strictly ascending", b.tractions_pa)));
    }
    b.discretisation.validate().map_err(|e| (field("discretisation"), e.to_string()))?;
    b.newton.validate().map_err(|e| (field("newton"), e.to_string()))?;
    if !(b.penalty.is_finite() && b.penalty > 0.0) {
        return Err((field("penalty"), format!("{}: must be positive", b.penalty)));
    }
    Ok(())
}

/// The filling is simulated from 0 kPa up: a recorded pressure p is filled to p − δ, so every
/// p − δ must be positive — the lowest pressure needs an offset bounded below it.
fn validate_filling_offset(c: &CalibrateJob, lowest_kpa: f64) -> Result<(), (String, String)> {
    match c.parameters.iter().position(|p| p.name == PRESSURE_OFFSET) {
        Some(k) if c.parameters[k].upper >= lowest_kpa => Err((
            format!("parameters[{k}].upper"),
            format!(
                "{} kPa: the offset must stay below the lowest filling pressure, {lowest_kpa} kPa (the model is filled to p − offset > 0)",
                c.parameters[k].upper
            ),
        )),
        None if lowest_kpa <= 0.0 => Err((
            "data.filling".into(),
            format!("a pressure of {lowest_kpa} kPa needs the `{PRESSURE_OFFSET}` parameter (the model fills from 0 kPa up)"),
        )),
        _ => Ok(()),
    }
}

//! A calibration against a recorded beat: the objective (its data and weights come from
//! [`lvcal_core::calibration::beat::BeatData`]), and the fit's tables and plots.

use super::job::DataSpec;
use crate::calibrate::found::{BeatFit, LandmarkFit};
use lvcal_core::calibration::beat::{BeatCase, BeatData, Comparison, COMPARED_LANDMARKS};
use lvcal_core::calibration::objective::Objective;
use lvcal_core::calibration::parameter::Param;
use lvcal_core::measured::recording::{Recording, Signal};
use lvcal_core::model::cycle::CycleSettings;
use lvcal_core::model::heart::HeartModel;

/// The data of `rec` as `spec` compares them: weighted by the signals' noise where it is given,
/// else by `spec.weights`; measured by `spec.measurement`.
fn beat_data(rec: &Recording, compare: Comparison, spec: &DataSpec) -> BeatData {
    let measurement = spec.measurement.unwrap_or_default();
    match &spec.noise {
        Some(noise) => BeatData::with_noise(rec, measurement, noise).expect("checked with the job"),
        None => {
            let mut d = BeatData::new(rec, compare, spec.weights).expect("checked with the job");
            d.outputs.measurement = measurement;
            d
        }
    }
}

/// The beat objective, the data vector, the weights and the data's effective number.
pub fn objective(
    lv: &HeartModel,
    names: &[Param],
    rec: &Recording,
    compare: Comparison,
    spec: &DataSpec,
) -> (Objective, Vec<f64>, Vec<f64>, Option<f64>) {
    let BeatData { outputs, data, weights, effective_size } = beat_data(rec, compare, spec);
    let objective = Objective::Beat { ventricle: Box::new(lv.clone()), names: names.to_vec(), outputs };
    (objective, data, weights, effective_size)
}

/// A family's objective: `lv`'s beat at its own cycle against `rec`, then each of `family`
/// at its cycle — the series compared, each beat weighted as a single-beat fit weighs it, so
/// every beat counts alike.
pub fn family_objective(
    lv: &HeartModel,
    names: &[Param],
    rec: &Recording,
    family: &[(Recording, CycleSettings)],
    spec: &DataSpec,
) -> (Objective, Vec<f64>, Vec<f64>, Option<f64>) {
    let (mut cases, mut data, mut weights, mut effective) = (Vec::new(), Vec::new(), Vec::new(), None);
    for (rec, cycle) in std::iter::once((rec, &lv.cycle)).chain(family.iter().map(|(r, c)| (r, c))) {
        let d = beat_data(rec, Comparison::Series, spec);
        cases.push(BeatCase { cycle: cycle.clone(), outputs: d.outputs });
        data.extend(d.data);
        weights.extend(d.weights);
        effective = d.effective_size.map(|e| e + effective.unwrap_or(0.0));
    }
    let objective = Objective::Beats { ventricle: Box::new(lv.clone()), names: names.to_vec(), beats: cases };
    (objective, data, weights, effective)
}

/// The fit (each signal's RMS, the landmarks), `fit.csv`, and the SVG plots (PV loop, P(t),
/// V(t)) of data and model.
pub fn fit_files(
    rec: &Recording,
    compare: Comparison,
    fitted: Option<&[f64]>,
) -> anyhow::Result<(BeatFit, Vec<(String, String)>)> {
    use crate::plot::{lines, Series};
    let n = rec.len();
    let model = |k: usize| fitted.map(|f| f[k]);
    let mut files = Vec::new();
    let mut fit = BeatFit::default();
    if compare != Comparison::Landmarks && rec.is_multirate() {
        files.extend(multirate_files(rec, fitted, &mut fit)?);
    } else if compare != Comparison::Landmarks {
        let mut csv = String::from("time_s,pressure_kPa_data,pressure_kPa_model,volume_mm3_data,volume_mm3_model\n");
        let cell = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
        for k in 0..n {
            csv.push_str(&format!(
                "{},{},{},{},{}\n",
                rec.time_s[k],
                rec.pressure_kpa[k],
                cell(model(k)),
                rec.volume_mm3[k],
                cell(model(n + k))
            ));
        }
        let rms = |off: usize, data: &[f64]| {
            fitted.map(|f| {
                (data.iter().enumerate().map(|(k, d)| (f[off + k] - d).powi(2)).sum::<f64>() / n as f64).sqrt()
            })
        };
        fit.series_rms =
            Some([("pressure_kPa", rms(0, &rec.pressure_kpa)), ("volume_mm3", rms(n, &rec.volume_mm3))].into());
        files.push(("fit.csv".to_string(), csv));
        let data_pts = |ys: &[f64], xs: &[f64]| xs.iter().zip(ys).map(|(x, y)| (*x, *y)).collect::<Vec<_>>();
        let model_pts = |off: usize, xs: &[f64]| {
            fitted.map_or(Vec::new(), |f| xs.iter().enumerate().map(|(k, x)| (*x, f[off + k])).collect())
        };
        let ml: Vec<f64> = rec.volume_mm3.iter().map(|v| v / 1e3).collect();
        let model_loop: Vec<(f64, f64)> =
            fitted.map_or(Vec::new(), |f| (0..n).map(|k| (f[n + k] / 1e3, f[k])).collect());
        let plots = [
            ("fit-pv.svg", "PV loop", "volume (ml)", "pressure (kPa)", data_pts(&rec.pressure_kpa, &ml), model_loop),
            (
                "fit-pressure.svg",
                "Pressure",
                "time (s)",
                "pressure (kPa)",
                data_pts(&rec.pressure_kpa, &rec.time_s),
                model_pts(0, &rec.time_s),
            ),
            (
                "fit-volume.svg",
                "Volume",
                "time (s)",
                "volume (mm³)",
                data_pts(&rec.volume_mm3, &rec.time_s),
                model_pts(n, &rec.time_s),
            ),
        ];
        for (name, title, x, y, data, model) in plots {
            let svg = lines(
                title,
                x,
                y,
                &[Series { label: "data", points: data }, Series { label: "model", points: model }],
            )?;
            files.push((name.to_string(), svg));
        }
    }
    if compare != Comparison::Series {
        let off = if compare == Comparison::Both { 2 * n } else { 0 };
        let marks = rec.landmarks().map_err(anyhow::Error::msg)?;
        let rows = COMPARED_LANDMARKS
            .iter()
            .enumerate()
            .map(|(k, kind)| LandmarkFit {
                landmark: kind.name(),
                pressure_kpa_data: marks[k].pressure_kpa,
                pressure_kpa_model: model(off + k),
                volume_mm3_data: marks[k].volume_mm3,
                volume_mm3_model: model(off + 3 + k),
            })
            .collect();
        fit.landmarks = Some(rows);
    }
    Ok((fit, files))
}

/// A recording whose signals keep their own times: `fit.csv` in long form (one row per signal
/// and time), each signal's RMS, and the plots — the LV and aortic pressures in one, the volume
/// frames, the loop at the frames (the model's pressure interpolated to them).
fn multirate_files(
    rec: &Recording,
    fitted: Option<&[f64]>,
    fit: &mut BeatFit,
) -> anyhow::Result<Vec<(String, String)>> {
    use crate::plot::{lines, Series};
    use lvcal_core::measured::signal::interpolate;
    let unit = |name: &str| match name {
        "pressure" => "pressure_kPa",
        "volume" => "volume_mm3",
        _ => "aortic_pressure_kPa",
    };
    let signals: Vec<(&str, Signal)> = rec.signals().into_iter().map(|(n, s)| (unit(n), s)).collect();
    let mut csv = String::from("signal,time_s,data,model\n");
    let (mut offset, mut rms, mut model_of) = (0, std::collections::BTreeMap::new(), Vec::new());
    for (name, s) in &signals {
        let m: Option<Vec<f64>> = fitted.map(|f| f[offset..offset + s.values.len()].to_vec());
        for (k, (t, d)) in s.time_s.iter().zip(&s.values).enumerate() {
            let cell = m.as_ref().map_or(String::new(), |m| m[k].to_string());
            csv.push_str(&format!("{name},{t},{d},{cell}\n"));
        }
        let r = m.as_ref().map(|m| {
            (m.iter().zip(&s.values).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / s.values.len() as f64).sqrt()
        });
        rms.insert(*name, r);
        offset += s.values.len();
        model_of.push(m);
    }
    fit.series_rms = Some(rms);
    let points = |t: &[f64], y: &[f64]| t.iter().zip(y).map(|(a, b)| (*a, *b)).collect::<Vec<_>>();
    let modelled = |i: usize| model_of[i].as_ref().map_or(Vec::new(), |m| points(&signals[i].1.time_s, m));
    let mut pressure = vec![
        Series { label: "LV data", points: points(&signals[0].1.time_s, &signals[0].1.values) },
        Series { label: "LV model", points: modelled(0) },
    ];
    if signals.len() > 2 {
        pressure.push(Series { label: "aortic data", points: points(&signals[2].1.time_s, &signals[2].1.values) });
        pressure.push(Series { label: "aortic model", points: modelled(2) });
    }
    let ml = |v: &[f64]| v.iter().map(|v| v / 1e3).collect::<Vec<f64>>();
    let model_loop = match (&model_of[0], &model_of[1]) {
        (Some(p), Some(v)) => {
            let at: Vec<f64> = rec.time_s.iter().map(|&t| interpolate(&signals[0].1.time_s, p, t)).collect();
            points(&ml(v), &at)
        }
        _ => Vec::new(),
    };
    let volume = [
        Series { label: "data", points: points(&rec.time_s, &rec.volume_mm3) },
        Series { label: "model", points: modelled(1) },
    ];
    let pv = [
        Series { label: "data", points: points(&ml(&rec.volume_mm3), &rec.pressure_kpa) },
        Series { label: "model", points: model_loop },
    ];
    Ok(vec![
        ("fit.csv".into(), csv),
        ("fit-pv.svg".into(), lines("PV loop", "volume (ml)", "pressure (kPa)", &pv)?),
        ("fit-pressure.svg".into(), lines("Pressure", "time (s)", "pressure (kPa)", &pressure)?),
        ("fit-volume.svg".into(), lines("Volume", "time (s)", "volume (mm³)", &volume)?),
    ])
}

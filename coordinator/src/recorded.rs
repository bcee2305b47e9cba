//! A calibration against a recorded beat: the objective (its data and weights come from
//! [`lvcal_core::systolic::BeatData`]), and the fit's tables and plots.

use lvcal_core::cycle::CycleSettings;
use lvcal_core::heart::HeartModel;
use lvcal_core::objective::Objective;
use lvcal_core::recording::Recording;
use lvcal_core::systolic::{BeatCase, BeatData, BeatWeights, Comparison};
use serde_json::{json, Value};

/// The beat objective, the data vector and the weights.
pub fn objective(
    lv: &HeartModel,
    names: &[String],
    rec: &Recording,
    compare: Comparison,
    w: BeatWeights,
) -> (Objective, Vec<f64>, Vec<f64>) {
    let BeatData { outputs, data, weights, .. } = BeatData::new(rec, compare, w).expect("checked with the job");
    let objective = Objective::Beat { ventricle: Box::new(lv.clone()), names: names.to_vec(), outputs };
    (objective, data, weights)
}

/// A family's objective: `lv`'s beat at its own cycle against `rec`, then each of `family`
/// at its cycle — the series compared, each beat weighted as a single-beat fit weighs it, so
/// every beat counts alike.
pub fn family_objective(
    lv: &HeartModel,
    names: &[String],
    rec: &Recording,
    family: &[(Recording, CycleSettings)],
    w: BeatWeights,
) -> (Objective, Vec<f64>, Vec<f64>) {
    let (mut cases, mut data, mut weights) = (Vec::new(), Vec::new(), Vec::new());
    for (rec, cycle) in std::iter::once((rec, &lv.cycle)).chain(family.iter().map(|(r, c)| (r, c))) {
        let d = BeatData::new(rec, Comparison::Series, w).expect("checked with the job");
        cases.push(BeatCase { cycle: cycle.clone(), outputs: d.outputs });
        data.extend(d.data);
        weights.extend(d.weights);
    }
    let objective = Objective::Beats { ventricle: Box::new(lv.clone()), names: names.to_vec(), beats: cases };
    (objective, data, weights)
}

/// The fit as JSON rows, `fit.csv`, and the SVG plots (PV loop, P(t), V(t)) of data and model.
pub fn fit_files(
    rec: &Recording,
    compare: Comparison,
    fitted: Option<&[f64]>,
) -> anyhow::Result<(Value, Vec<(String, String)>)> {
    use crate::plot::{lines, Series};
    let n = rec.len();
    let model = |k: usize| fitted.map(|f| f[k]);
    let mut files = Vec::new();
    let mut fit = json!({});
    if compare != Comparison::Landmarks {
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
        fit["series_rms"] = json!({"pressure_kPa": rms(0, &rec.pressure_kpa), "volume_mm3": rms(n, &rec.volume_mm3)});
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
        let rows: Vec<Value> = ["end_ivc", "peak_pressure", "end_ejection"]
            .iter()
            .enumerate()
            .map(|(k, name)| {
                json!({
                    "landmark": name,
                    "pressure_kPa_data": marks[k].pressure_kpa, "pressure_kPa_model": model(off + k),
                    "volume_mm3_data": marks[k].volume_mm3, "volume_mm3_model": model(off + 3 + k),
                })
            })
            .collect();
        fit["landmarks"] = json!(rows);
    }
    Ok((fit, files))
}

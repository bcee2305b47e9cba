//! The diagnosis as a page (`report.md`) and plots: residuals against time with the phases
//! shaded, data beside the baseline and the best extended model, and the candidates' tests.

use crate::plot::{lines, Series};
use lvcal_core::diagnosis::report::{Baseline, Bound, Diagnosis, Estimate, Prediction, Step, Verdict};
use lvcal_core::diagnosis::Heldout;
use lvcal_core::measured::recording::{interpolate, Recording, Signal};
use lvcal_core::model::cycle::Phase;
use plotters::prelude::*;

/// `report.md`: what is wrong, the cause, the gain (on the `heldout` beats, by their labels).
pub fn markdown(d: &Diagnosis, heldout: &[Heldout]) -> String {
    let mut s = String::from("# Diagnosis of a recorded beat\n\n");
    s += &match d.verdict {
        Verdict::Explained => format!(
            "**Verdict: explained** by `{}`{} — {}.{}\n\n",
            d.cause.as_deref().unwrap_or("?"),
            d.also.iter().map(|c| format!(" and `{c}`")).collect::<String>(),
            d.candidates.first().map_or("", |c| c.meaning.as_str()),
            if d.alternatives.is_empty() {
                String::new()
            } else {
                format!(" These data fit {} equally well (ΔBIC < 2).", d.alternatives.join(", "))
            }
        ),
        Verdict::NoMisfit => "**Verdict: no misfit.** The baseline fits the recording at its noise and no candidate \
                              cause is significant.\n\n"
            .into(),
        Verdict::Unexplained => format!(
            "**Verdict: unexplained.** The baseline misfits the recording and no candidate removes it{}.\n\n",
            d.closest.as_ref().map_or(String::new(), |c| format!("; `{c}` comes closest"))
        ),
    };
    if let Some(best) = d.candidates.first().filter(|_| d.verdict == Verdict::Explained) {
        for c in &best.confounded_with {
            s += &format!(
                "These data cannot tell `{}` from `{}`: of the gain the first explains, the second leaves a part at the \
                 noise (χ² = {:.1}, p = {:.2}; principal cosine {:.3}). They differ most in the {}: data there, or a \
                 held-out beat at another load, would separate them.\n\n",
                best.cause, c.with, c.separation, c.p_value, c.cosine, c.differ_most
            );
        }
    }
    s += &bounds(&d.baseline, d.significance);
    let lof = &d.baseline.lack_of_fit;
    // The aortic pressure's part of each, where the recording has it.
    let aortic =
        |x: Option<f64>, digits: usize, unit: &str| x.map_or(String::new(), |a| format!(", aortic {a:.digits$}{unit}"));
    s += &format!(
        "## What the model gets wrong\n\nNoise estimated from the data alone (third differences within phases): \
         {:.3} kPa, {:.0} mm³{}. The baseline fit ({}) leaves a weighted residual {:.2} times the noise variance \
         (pressure {:.2}, volume {:.2}{}; 1 is the noise), lack-of-fit p = {:.2e} (against its null simulated for this fit). RMS misfit {:.3} kPa, {:.0} mm³{}.\n\n",
        d.noise.pressure_kpa,
        d.noise.volume_mm3,
        aortic(d.noise.aortic_kpa, 3, " kPa"),
        d.baseline.stop_reason,
        lof.statistic,
        lof.pressure[0],
        lof.volume[0],
        aortic(lof.aortic.map(|a| a[0]), 2, ""),
        lof.p_value,
        d.baseline.rms.pressure_kpa,
        d.baseline.rms.volume_mm3,
        aortic(d.baseline.rms.aortic_kpa, 3, " kPa")
    );
    if let Some(c) = &d.baseline.continued {
        s += &format!(
            "The job's reduction criterion had stopped the baseline short of its optimum ({}, weighted RSS {:.6e} after {} \
             iterations); it was continued without it to weighted RSS {:.6e}.\n\n",
            c.stop_reason, c.rss, c.iterations, d.baseline.rss
        );
    }
    for m in &d.baseline.misfits {
        s += &format!("- {m}\n");
    }
    if let Some(r) = &d.baseline.refined {
        let [nt, nl, nc] = r.particles;
        s += &match (r.rss, &r.failed) {
            (Some(rss), _) => format!(
                "\nThe baseline θ̂ on the next finer lattice ([{nt}, {nl}, {nc}]): weighted RSS {rss:.4e} against the \
                 baseline's {:.4e} — {:.0} % of the misfit above the noise is the model's discretisation. A cause whose \
                 fit does no better than that is not named.\n",
                d.baseline.rss,
                100.0 * r.removed
            ),
            (None, failed) => format!(
                "\nThe baseline θ̂ on the next finer lattice ([{nt}, {nl}, {nc}]) failed: {}.\n",
                failed.as_deref().unwrap_or("?")
            ),
        };
    }
    s += "\n| quantity | phase | points | mean misfit (data − model) | z | timing shift (ms) | z | runs p |\n|---|---|---:|---:|---:|---:|---:|---:|\n";
    for p in &d.baseline.structure {
        s += &format!(
            "| {} | {} | {} | {:.4} | {:.1} | {} | {} | {} |\n",
            p.quantity,
            p.phase.name(),
            p.points,
            p.mean,
            p.mean_z,
            p.shift_s.map_or("–".into(), |d| format!("{:.1}", d * 1e3)),
            p.shift_z.map_or("–".into(), |z| format!("{z:.1}")),
            p.runs.map_or("–".into(), |r| format!("{:.1e}", r.p_value))
        );
    }
    s += &format!(
        "\n## Candidate causes\n\nScore tests at the baseline fit (Holm-adjusted over {} candidates, family-wise α = {}); \
         the best fitted in full, each from the best of the baseline's solution and its Gauss–Newton one-step points.\n\n\
         | cause | score p (adjusted) | fitted ψ ± se | LR p | ΔAIC | ΔBIC | RMS after (kPa, mm³) | lack of fit after | fit's stop | RSS at ψ₀ / baseline |\n\
         |---|---:|---|---:|---:|---:|---|---:|---|---:|\n",
        d.candidates.len(),
        d.significance
    );
    let baseline_rss = d.baseline.rss;
    for c in &d.candidates {
        let psi: Vec<String> = c
            .parameters
            .iter()
            .map(|p| match (p.std_error, &c.untestable) {
                (_, Some(why)) => format!("{}: untestable, {why}", p.name),
                (Some(se), _) if c.fitted => format!("{} = {:.4e} ± {:.1e}", p.name, p.value, se),
                _ => p.name.clone(),
            })
            .collect();
        let opt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("–".to_string(), f);
        s += &format!(
            "| `{}` | {:.1e} ({:.1e}) | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            c.cause,
            c.score.p_value,
            c.score.p_adjusted,
            psi.join("; "),
            opt(c.lr.map(|t| t.p_value), &|v| format!("{v:.1e}")),
            opt(c.delta_aic, &|v| format!("{v:.1}")),
            opt(c.delta_bic, &|v| format!("{v:.1}")),
            c.rms.map_or("–".into(), |r| format!("{:.3}, {:.0}", r.pressure_kpa, r.volume_mm3)),
            opt(c.lack_of_fit.map(|l| l.statistic), &|v| format!("{v:.2}")),
            c.stop_reason.as_deref().unwrap_or("–"),
            opt(c.rss_at_neutral.map(|r| r / baseline_rss), &|v| format!("{v:.4}")),
        );
    }
    s += &theta_table(d);
    for step in &d.forward {
        let c = &step.added;
        s += &format!(
            "\nForward step: `{}` fitted on top of {} (score p {:.1e}, adjusted {:.1e}; LR p {}; ΔBIC {}; lack of fit after {}): {}.\n",
            c.cause,
            step.to.iter().map(|t| format!("`{t}`")).collect::<Vec<_>>().join(" + "),
            c.score.p_value,
            c.score.p_adjusted,
            c.lr.map_or("–".into(), |t| format!("{:.1e}", t.p_value)),
            c.delta_bic.map_or("–".into(), |v| format!("{v:.1}")),
            c.lack_of_fit.map_or("–".into(), |l| format!("{:.2} (p {:.1e})", l.statistic, l.p_value)),
            match (step.kept, c.heldout_worse) {
                (true, _) => "kept",
                (false, true) => "not kept: it predicts the held-out beats worse than the fit before it (one signal by more than its noise, or all together)",
                (false, false) => "not kept",
            }
        );
    }
    for c in d.candidates.iter().filter(|c| c.heldout_worse) {
        s += &format!(
            "\n`{}` fits the recorded beat better but predicts the held-out beats worse than the baseline: it is not named.\n",
            c.cause
        );
    }
    if d.baseline_unsettled {
        s += "\nThe baseline stayed unsettled: after its refits an extended fit's θ̂ at ψ₀ still fitted better, so no \
              cause is named for what θ alone gives.\n";
    }
    for r in &d.baseline_refits {
        s += &format!(
            "\nThe baseline was refitted: `{}`'s θ̂ with ψ at its neutral value gave RSS {:.6e}, below the baseline's {:.6e} — \
             the baseline had not reached its optimum (from it the verdict was `{:?}`{}), and the diagnosis above is the one \
             made from the refit.\n",
            r.from,
            r.rss_at_neutral,
            r.rss_baseline,
            r.verdict_before,
            r.cause_before.as_ref().map_or(String::new(), |c| format!(", `{c}`"))
        );
    }
    if !d.baseline.heldout_rms.is_empty() {
        let aortic = d.baseline.rms.aortic_kpa.is_some();
        let unit = if aortic { "LV kPa, mm³, aortic kPa" } else { "kPa, mm³" };
        // A column per fit: each fitted candidate, then each forward step's set.
        let mut fits: Vec<(String, &[Prediction])> =
            d.candidates.iter().filter(|c| c.fitted).map(|c| (format!("`{}`", c.cause), &c.heldout_rms[..])).collect();
        for step in &d.forward {
            fits.push((step_label(step), &step.added.heldout_rms[..]));
        }
        s += &format!("\n## Held-out beats (predicted, never fitted)\n\nRMS misfit ({unit}).\n\n| beat | baseline |");
        for (label, _) in &fits {
            s += &format!(" {label} |");
        }
        s += &format!("\n|---:|---|{}\n", "---|".repeat(fits.len()));
        let cell = |p: Option<&Prediction>| match p {
            Some(Prediction::Rms(r)) => format!(
                "{:.3}, {:.0}{}",
                r.pressure_kpa,
                r.volume_mm3,
                r.aortic_kpa.map_or(String::new(), |a| format!(", {a:.3}"))
            ),
            Some(Prediction::Failed { failed }) => format!("failed: {failed}"),
            None => "–".into(),
        };
        for (k, (b, h)) in d.baseline.heldout_rms.iter().zip(heldout).enumerate() {
            s += &format!("| {} | {} |", h.label, cell(Some(b)));
            for (_, p) in &fits {
                s += &format!(" {} |", cell(p.get(k)));
            }
            s += "\n";
        }
    }
    s += "\n## Simulations by step\n\n| round | step | simulations |\n|---:|---|---:|\n";
    for c in &d.simulations_by_step {
        s += &format!("| {} | {} | {} |\n", c.round, c.step, c.simulations);
    }
    s += &format!(
        "\n{} simulations ({} points asked again, answered from memory). Files: diagnosis.json, residuals.svg, \
         fit-pressure.svg, fit-volume.svg, fit-pv.svg, candidates.svg.\n",
        d.simulations, d.remembered
    );
    s
}

/// The plots, as (file name, SVG): each signal's data beside the baseline and the best
/// extension ([`Diagnosis::drawn`]: the causes kept together, else the best candidate; the
/// aortic pressure in the pressure's plot), the residuals, the candidates.
pub fn plots(d: &Diagnosis, rec: &Recording) -> anyhow::Result<Vec<(String, String)>> {
    let drawn = d.drawn();
    let best = drawn.as_ref().map(|(label, m)| (label.as_str(), *m));
    let signals = with_offsets(rec);
    let mut files = Vec::new();
    for (name, unit) in [("pressure", "pressure (kPa)"), ("volume", "volume (mm³)")] {
        let mut series = Vec::new();
        for (signal, k0, s) in signals.iter().filter(|(n, ..)| *n == name || (name == "pressure" && *n == "aortic")) {
            let n = s.values.len();
            let curve = |y: &[f64]| s.time_s.iter().zip(y).map(|(a, b)| (*a, *b)).collect::<Vec<_>>();
            let label =
                |what: &'static str| if *signal == "aortic" { format!("aortic {what}") } else { what.to_string() };
            series.push((label("data"), curve(&s.values)));
            series.push((label("baseline"), curve(&d.baseline.model[*k0..k0 + n])));
            if let Some((cause, m)) = best {
                series.push((
                    if *signal == "aortic" { format!("aortic {cause}") } else { cause.to_string() },
                    curve(&m[*k0..k0 + n]),
                ));
            }
        }
        let series: Vec<Series> = series.iter().map(|(l, p)| Series { label: l, points: p.clone() }).collect();
        files.push((
            format!("fit-{name}.svg"),
            lines(&format!("Recorded {name} and models"), "time (s)", unit, &series)?,
        ));
    }
    if let Some(pv) = frame_loops(d, &signals, best) {
        files.push((
            "fit-pv.svg".into(),
            lines("Recorded loop and models, at the volume frames", "volume (mm³)", "pressure (kPa)", &pv)?,
        ));
    }
    files.push(("residuals.svg".into(), residuals(d, rec)?));
    files.push(("candidates.svg".into(), candidates(d)?));
    Ok(files)
}

/// The pressure–volume loops at the volume frames — each frame's volume against the LV pressure
/// interpolated linearly to the frame's time — of the data, the baseline and the best
/// candidate; `None` without both signals.
fn frame_loops<'a>(
    d: &Diagnosis,
    signals: &[(&'static str, usize, Signal)],
    best: Option<(&'a str, &[f64])>,
) -> Option<Vec<Series<'a>>> {
    let find = |name: &str| signals.iter().find(|(n, ..)| *n == name);
    let ((_, kp, p), (_, kv, v)) = (find("pressure")?, find("volume")?);
    let (np, nv) = (p.values.len(), v.values.len());
    if np == 0 {
        return None;
    }
    let curve = |pressure: &[f64], volume: &[f64]| -> Vec<(f64, f64)> {
        v.time_s.iter().zip(volume).map(|(t, vol)| (*vol, interpolate(&p.time_s, pressure, *t))).collect()
    };
    let mut out = vec![
        Series { label: "data", points: curve(&p.values, &v.values) },
        Series { label: "baseline", points: curve(&d.baseline.model[*kp..kp + np], &d.baseline.model[*kv..kv + nv]) },
    ];
    if let Some((cause, m)) = best {
        out.push(Series { label: cause, points: curve(&m[*kp..kp + np], &m[*kv..kv + nv]) });
    }
    Some(out)
}

/// The recording's signals with each one's offset in the outputs.
fn with_offsets(rec: &Recording) -> Vec<(&'static str, usize, Signal)> {
    let mut offset = 0;
    rec.signals()
        .into_iter()
        .map(|(name, s)| {
            offset += s.values.len();
            (name, offset - s.values.len(), s)
        })
        .collect()
}

/// Baseline residuals (data − model) in noise units against time, each signal, with the
/// recording's phases shaded (the pressure's).
fn residuals(d: &Diagnosis, rec: &Recording) -> anyhow::Result<String> {
    let sd = |name: &str| match name {
        "pressure" => d.noise.pressure_kpa,
        "volume" => d.noise.volume_mm3,
        _ => d.noise.aortic_kpa.unwrap_or(f64::NAN),
    };
    let curves: Vec<(&str, Vec<(f64, f64)>)> = with_offsets(rec)
        .into_iter()
        .map(|(name, k, s)| {
            let z = s.time_s.iter().zip(&s.values).enumerate();
            (name, z.map(|(i, (t, y))| (*t, (y - d.baseline.model[k + i]) / sd(name))).collect())
        })
        .collect();
    let ymax = crate::plot::span(curves.iter().flat_map(|c| c.1.iter().map(|(_, y)| y.abs())).chain([3.0])).end;
    let pressure = rec.pressure_signal();
    let n = pressure.time_s.len();
    let (t0, t1) = (pressure.time_s[0].min(rec.time_s[0]), pressure.time_s[n - 1].max(rec.time_s[rec.len() - 1]));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 480)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("Baseline residuals, phases shaded", ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(t0..t1, -ymax..ymax)?;
        chart.configure_mesh().x_desc("time (s)").y_desc("(data − model) / noise σ̂ (dimensionless)").draw()?;
        if let Some(phase) = &pressure.phase {
            let shade = |ph: Phase| match ph {
                Phase::Ivc => RGBColor(255, 236, 210),
                Phase::Ejection => RGBColor(214, 234, 248),
                Phase::Ivr => RGBColor(226, 245, 224),
                Phase::Refilling => RGBColor(240, 240, 240),
            };
            let mut k = 0;
            while k < n {
                let j = (k..n).find(|&j| phase[j] != phase[k]).unwrap_or(n);
                let (a, b) = (pressure.time_s[k], pressure.time_s[(j).min(n - 1)]);
                chart
                    .draw_series(std::iter::once(Rectangle::new([(a, -ymax), (b, ymax)], shade(phase[k]).filled())))?;
                k = j;
            }
        }
        for (k, (label, pts)) in curves.into_iter().enumerate() {
            let colour = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        root.present()?;
    }
    Ok(svg)
}

/// −log10 of each candidate's score p-value and, where fitted, its LR p-value.
fn candidates(d: &Diagnosis) -> anyhow::Result<String> {
    let m = d.candidates.len().max(1);
    let lg = |p: f64| -(p.max(1e-300)).log10();
    let top = d.candidates.iter().fold(-d.significance.log10() + 1.0, |a, c| {
        a.max(lg(c.score.p_value)).max(c.lr.map_or(0.0, |t| lg(t.p_value)))
    });
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 60 + 40 * m as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("Candidate causes: score (blue) and likelihood-ratio (red) tests", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(170)
            .build_cartesian_2d(0.0..top * 1.05, 0.0..m as f64)?;
        let names: Vec<String> = d.candidates.iter().map(|c| c.cause.clone()).collect();
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(m)
            .y_label_formatter(&|y| names.get(*y as usize).cloned().unwrap_or_default())
            .x_desc("−log10 p-value (dimensionless); dashed: family-wise α")
            .draw()?;
        for (k, c) in d.candidates.iter().enumerate() {
            let y = k as f64;
            chart.draw_series(std::iter::once(Rectangle::new(
                [(0.0, y + 0.15), (lg(c.score.p_value), y + 0.45)],
                BLUE.mix(0.7).filled(),
            )))?;
            if let Some(t) = c.lr {
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(0.0, y + 0.55), (lg(t.p_value), y + 0.85)],
                    RED.mix(0.7).filled(),
                )))?;
            }
        }
        let a = -d.significance.log10();
        chart.draw_series(DashedLineSeries::new(vec![(a, 0.0), (a, m as f64)], 5, 5, BLACK.stroke_width(1)))?;
        root.present()?;
    }
    Ok(svg)
}

/// Where each fit put θ: the baseline's θ̂ beside every extended fit's (each forward step's
/// included), ± its standard error — a cause that wins by moving θ, not by its ψ, shows here,
/// and the points are those at which to probe a fit's columns. A standard error the fit could
/// not give (its parameter in a combination the data do not determine) says so.
fn theta_table(d: &Diagnosis) -> String {
    let fits: Vec<(String, &[Estimate])> = d
        .candidates
        .iter()
        .filter(|c| c.fitted)
        .map(|c| (format!("`{}`", c.cause), &c.theta[..]))
        .chain(d.forward.iter().map(|step| (step_label(step), &step.added.theta[..])))
        .collect();
    if fits.is_empty() {
        return String::new();
    }
    let cell = |e: Option<&Estimate>| {
        e.map_or("–".into(), |e| {
            let bound = e.at_bound.map_or(String::new(), |b| format!(" ({b:?} bound)").to_lowercase());
            e.std_error.map_or(format!("{:.4e}, se undetermined{bound}", e.value), |se| {
                format!("{:.4e} ± {se:.1e}{bound}", e.value)
            })
        })
    };
    let mut s = String::from("\nθ̂ of each fit (± se):\n\n| parameter | baseline |");
    for (label, _) in &fits {
        s += &format!(" {label} |");
    }
    s += &format!("\n|---|---:|{}\n", "---:|".repeat(fits.len()));
    for b in &d.baseline.parameters {
        s += &format!("| `{}` | {} |", b.name, cell(Some(b)));
        for (_, theta) in &fits {
            s += &format!(" {} |", cell(theta.iter().find(|e| e.name == b.name)));
        }
        s += "\n";
    }
    s
}

/// A forward step's column label: the causes of its fit, `a` + `b`.
fn step_label(step: &Step) -> String {
    let set: Vec<String> = step.to.iter().chain([&step.added.cause]).map(|t| format!("`{t}`")).collect();
    set.join(" + ")
}

/// The baseline's parameters on a bound: whether the data pull each past it (its one-sided
/// score test) and, where any does, what the fit with those bounds moved outward gives.
fn bounds(b: &Baseline, alpha: f64) -> String {
    if b.held_bounds.is_empty() {
        return String::new();
    }
    let held: Vec<String> = b
        .held_bounds
        .iter()
        .map(|h| {
            let bound = if h.bound == Bound::Lower { "lower" } else { "upper" };
            format!(
                "`{}` on its {bound} bound {:.4e} (score for moving past it χ² = {:.1}, Holm p = {:.1e})",
                h.name, h.value, h.score.statistic, h.adjusted
            )
        })
        .collect();
    let mut s = format!(
        "The baseline ended with {}: there a value is the constraint's, not the data's, and its column takes no part in \
         the score tests.",
        held.join("; ")
    );
    s += &match &b.relaxed {
        Some(r) => {
            let moved: Vec<String> =
                r.moved.iter().map(|m| format!("`{}` {:.4e} → {:.4e}", m.name, m.from, m.to)).collect();
            let values: Vec<String> = r.parameters.iter().map(|p| format!("`{}` = {:.4e}", p.name, p.value)).collect();
            format!(
                " The bounds matter: refitted with {} ({}), the baseline reaches weighted RSS {:.6e} against {:.6e} at {}. \
                 A cause whose fit does no better than that is not named.\n\n",
                moved.join(", "),
                r.stop_reason,
                r.rss,
                b.rss,
                values.join(", ")
            )
        }
        None => format!(" No bound holds the data back (every Holm p above α = {alpha}).\n\n"),
    };
    s
}

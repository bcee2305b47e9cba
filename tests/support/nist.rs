//! The NIST StRD nonlinear-regression problems (tests/data/nist-strd, public-domain reference
//! data copied unmodified): parser, model functions and the log relative error used to judge
//! a fit (LRE ≥ 4 on every parameter, the criterion Ceres uses).

use std::path::Path;

/// One NIST problem.
#[derive(Clone, Debug)]
pub struct NistProblem {
    /// Dataset name (file stem).
    pub name: String,
    /// Starting vectors 1 (far) and 2 (near).
    pub starts: [Vec<f64>; 2],
    /// Certified parameter values.
    pub certified: Vec<f64>,
    /// Certified standard deviations of the parameters.
    pub certified_sd: Vec<f64>,
    /// Certified residual sum of squares.
    pub certified_rss: f64,
    /// Response values.
    pub y: Vec<f64>,
    /// Predictor rows (one or two columns).
    pub x: Vec<Vec<f64>>,
}

/// All 27 problem names, in NIST's order of difficulty.
pub const NAMES: [&str; 27] = [
    "Misra1a", "Chwirut2", "Chwirut1", "Lanczos3", "Gauss1", "Gauss2", "DanWood", "Misra1b", "Kirby2", "Hahn1",
    "Nelson", "MGH17", "Lanczos1", "Lanczos2", "Gauss3", "Misra1c", "Misra1d", "Roszman1", "ENSO", "MGH09", "Thurber",
    "BoxBOD", "Rat42", "MGH10", "Eckerle4", "Rat43", "Bennett5",
];

fn numbers(line: &str) -> Vec<f64> {
    line.split_whitespace().filter_map(|t| t.parse::<f64>().ok()).collect()
}

/// Reads `tests/data/nist-strd/<name>.dat`.
pub fn load(name: &str) -> NistProblem {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/nist-strd").join(format!("{name}.dat"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut starts = [Vec::new(), Vec::new()];
    let (mut certified, mut certified_sd) = (Vec::new(), Vec::new());
    let mut certified_rss = f64::NAN;
    let (mut y, mut x) = (Vec::new(), Vec::new());
    let mut in_data = false;
    for line in text.lines() {
        let t = line.trim();
        if in_data {
            let v = numbers(t);
            if !v.is_empty() {
                y.push(v[0]);
                x.push(v[1..].to_vec());
            }
        } else if t.starts_with('b') && t.contains('=') && t[1..].chars().next().is_some_and(|c| c.is_ascii_digit()) {
            let v = numbers(t.split_once('=').unwrap().1);
            starts[0].push(v[0]);
            starts[1].push(v[1]);
            certified.push(v[2]);
            certified_sd.push(v[3]);
        } else if t.starts_with("Residual Sum of Squares:") {
            certified_rss = numbers(t)[0];
        } else if t.starts_with("Data:") && t.split_whitespace().nth(1) == Some("y") {
            in_data = true;
        }
    }
    NistProblem { name: name.to_string(), starts, certified, certified_sd, certified_rss, y, x }
}

/// The model f(b, x) of each problem (Nelson's response is log y).
pub fn model(name: &str, b: &[f64], x: &[f64]) -> f64 {
    use std::f64::consts::PI;
    let x0 = x[0];
    match name {
        "Misra1a" | "BoxBOD" => b[0] * (1.0 - (-b[1] * x0).exp()),
        "Chwirut1" | "Chwirut2" => (-b[0] * x0).exp() / (b[1] + b[2] * x0),
        "Lanczos1" | "Lanczos2" | "Lanczos3" => {
            b[0] * (-b[1] * x0).exp() + b[2] * (-b[3] * x0).exp() + b[4] * (-b[5] * x0).exp()
        }
        "Gauss1" | "Gauss2" | "Gauss3" => {
            b[0] * (-b[1] * x0).exp()
                + b[2] * (-(x0 - b[3]).powi(2) / (b[4] * b[4])).exp()
                + b[5] * (-(x0 - b[6]).powi(2) / (b[7] * b[7])).exp()
        }
        "DanWood" => b[0] * x0.powf(b[1]),
        "Misra1b" => b[0] * (1.0 - (1.0 + b[1] * x0 / 2.0).powi(-2)),
        "Kirby2" => (b[0] + b[1] * x0 + b[2] * x0 * x0) / (1.0 + b[3] * x0 + b[4] * x0 * x0),
        "Hahn1" | "Thurber" => {
            (b[0] + b[1] * x0 + b[2] * x0.powi(2) + b[3] * x0.powi(3))
                / (1.0 + b[4] * x0 + b[5] * x0.powi(2) + b[6] * x0.powi(3))
        }
        "Nelson" => b[0] - b[1] * x0 * (-b[2] * x[1]).exp(),
        "MGH17" => b[0] + b[1] * (-x0 * b[3]).exp() + b[2] * (-x0 * b[4]).exp(),
        "Misra1c" => b[0] * (1.0 - (1.0 + 2.0 * b[1] * x0).powf(-0.5)),
        "Misra1d" => b[0] * b[1] * x0 / (1.0 + b[1] * x0),
        // NIST's certified b1 takes arctan on the branch of atan2 (as Ceres does).
        "Roszman1" => b[0] - b[1] * x0 - b[2].atan2(x0 - b[3]) / PI,
        "ENSO" => {
            b[0] + b[1] * (2.0 * PI * x0 / 12.0).cos()
                + b[2] * (2.0 * PI * x0 / 12.0).sin()
                + b[4] * (2.0 * PI * x0 / b[3]).cos()
                + b[5] * (2.0 * PI * x0 / b[3]).sin()
                + b[7] * (2.0 * PI * x0 / b[6]).cos()
                + b[8] * (2.0 * PI * x0 / b[6]).sin()
        }
        "MGH09" => b[0] * (x0 * x0 + x0 * b[1]) / (x0 * x0 + x0 * b[2] + b[3]),
        "Rat42" => b[0] / (1.0 + (b[1] - b[2] * x0).exp()),
        "MGH10" => b[0] * (b[1] / (x0 + b[2])).exp(),
        "Eckerle4" => (b[0] / b[1]) * (-0.5 * ((x0 - b[2]) / b[1]).powi(2)).exp(),
        "Rat43" => b[0] / (1.0 + (b[1] - b[2] * x0).exp()).powf(1.0 / b[3]),
        "Bennett5" => b[0] * (b[1] + x0).powf(-1.0 / b[2]),
        _ => panic!("unknown NIST problem {name}"),
    }
}

impl NistProblem {
    /// The response the model predicts (log y for Nelson).
    pub fn response(&self) -> Vec<f64> {
        if self.name == "Nelson" {
            self.y.iter().map(|v| v.ln()).collect()
        } else {
            self.y.clone()
        }
    }

    /// Model predictions at every data point.
    pub fn predict(&self, b: &[f64]) -> Vec<f64> {
        self.x.iter().map(|x| model(&self.name, b, x)).collect()
    }
}

/// Log relative error −log₁₀(|x − c| / |c|), capped at 11 (NIST's 11 significant digits).
pub fn lre(x: f64, certified: f64) -> f64 {
    if !x.is_finite() {
        return 0.0;
    }
    let rel = (x - certified).abs() / certified.abs();
    if rel == 0.0 {
        11.0
    } else {
        (-rel.log10()).clamp(0.0, 11.0)
    }
}

/// Optimiser settings for the suite: run to full precision (as Ceres's and scipy's NIST runs do).
pub fn options() -> lvcal_core::calibration::optim::Options {
    lvcal_core::calibration::optim::Options {
        eps_cost: 0.0,
        eps_gradient: 1e-12,
        eps_step: 1e-12,
        eps_reduction: 1e-15,
        max_iterations: 1000,
        ..Default::default()
    }
}

/// One problem-start fitted by lvcal.
pub struct Outcome {
    /// The problem.
    pub problem: NistProblem,
    /// 1 or 2.
    pub start: usize,
    /// The optimiser's report.
    pub report: lvcal_core::calibration::optim::Report,
    /// Smallest LRE over the parameters.
    pub min_lre: f64,
}

/// Fits all 54 problem-starts.
pub fn fit_all() -> Vec<Outcome> {
    use lvcal_core::calibration::optim::{minimise, EvalFailure, Problem};
    let mut out = Vec::new();
    for name in NAMES {
        let p = load(name);
        for (s, start) in p.starts.iter().enumerate() {
            let names = (1..=start.len()).map(|i| format!("b{i}")).collect();
            let problem = Problem::unbounded(names, p.response());
            let mut eval = |b: &[f64]| -> Result<Vec<f64>, EvalFailure> { Ok(p.predict(b)) };
            let report = minimise(&problem, start, &options(), &mut eval);
            let min_lre = report.theta.iter().zip(&p.certified).map(|(x, c)| lre(*x, *c)).fold(11.0, f64::min);
            out.push(Outcome { problem: p.clone(), start: s + 1, report, min_lre });
        }
    }
    out
}

//! The subject job's plan: the stages it runs, built from the import — which beats the passive
//! stage fits, each beat's recording and cycle (its preload, valve pressures and measured
//! refilling), and the calibration of the beats on the passive stage's fit.

use super::job::{SubjectJob, Weighting};
use crate::calibrate::found::Calibration;
use crate::calibrate::job::{CalibrateJob, CalibrationModel, DataSpec};
use lvcal_core::calibration::beat::Comparison;
use lvcal_core::calibration::parameter::PRESSURE_OFFSET;
use lvcal_core::measured::beats::MeasuredBeat;
use lvcal_core::measured::recording::Recording;
use lvcal_core::mechanics::cavity::PvPoint;
use lvcal_core::model::cycle::CycleSettings;
use lvcal_core::model::heart::HeartModel;
use lvcal_core::model::ventricle::VentricleError;

impl SubjectJob {
    /// The imported beat numbered `k`.
    pub fn beat(&self, k: usize) -> &MeasuredBeat {
        self.imported.beats.iter().find(|b| b.summary.beat == k).expect("checked with the job")
    }
}

impl SubjectJob {
    /// The heart the passive stage fitted — the job's model with the fitted passive parameters —
    /// and the catheter's pressure offset it found (kPa; 0 where not fitted): what the beats'
    /// stage starts from.
    pub fn passive_fit(&self, passive: &Calibration) -> Result<(HeartModel, f64), VentricleError> {
        let offset = passive.value(PRESSURE_OFFSET).unwrap_or(0.0);
        let (ids, values): (Vec<_>, Vec<f64>) =
            passive.parameters.iter().filter_map(|e| Some((e.name.heart()?, e.value))).unzip();
        Ok((self.model.with_parameters(&ids, &values)?, offset))
    }

    /// The beats whose end-diastolic pairs the passive stage fits: those named, or the
    /// occlusion's — every beat up to the one with the smallest end-diastolic volume that the
    /// import did not flag. The beats after it are the release, where the pressure recovers
    /// before the volume does: not points of the wall's filling curve.
    pub fn passive_beats(&self) -> Vec<usize> {
        if let Some(b) = &self.passive.beats {
            return b.clone();
        }
        let beats = &self.imported.beats;
        let smallest =
            beats.iter().min_by(|a, b| a.summary.edv_mm3.total_cmp(&b.summary.edv_mm3)).map_or(0, |b| b.summary.beat);
        beats
            .iter()
            .filter(|b| b.summary.beat <= smallest && !b.summary.flags.iter().any(|f| f.distrusts()))
            .map(|b| b.summary.beat)
            .collect()
    }

    /// The passive stage as a calibration: the wall's filling curve against the (EDP, EDV) of
    /// [`Self::passive_beats`], ascending in pressure (of beats with the same EDP to the
    /// printed digit, the first).
    pub fn passive_job(&self) -> CalibrateJob {
        let mut points: Vec<PvPoint> = self
            .passive_beats()
            .iter()
            .map(|&k| {
                let s = &self.beat(k).summary;
                PvPoint { pressure_kpa: s.edp_kpa, volume_mm3: s.edv_mm3 }
            })
            .collect();
        points.sort_by(|a, b| a.pressure_kpa.total_cmp(&b.pressure_kpa));
        points.dedup_by(|b, a| b.pressure_kpa <= a.pressure_kpa);
        CalibrateJob {
            model: CalibrationModel::Ventricle(Box::new(self.model.clone())),
            parameters: self.passive.parameters.clone(),
            data: DataSpec {
                recording: None,
                compare: None,
                weights: Default::default(),
                tip_deflection_m: None,
                filling: Some(points),
                noise: None,
                measurement: None,
            },
            recording: None,
            family: Vec::new(),
            optimiser: self.passive.optimiser.clone().unwrap_or_else(|| self.optimiser.clone()),
        }
    }

    /// Beat `k` on the true pressure scale (recorded − `offset_kpa`): its recording, and the
    /// cycle of `model` with the beat's preload, valve pressures and refilling to its next
    /// end-diastole. Where the recording has the pressure at its own rate, the atrium's pressure
    /// is the measured LV pressure from the beat's mitral opening (its compared samples) on the
    /// beat's clock, held to the next end-diastole ([`CycleSettings::atrial_pressure`]): the
    /// model's valve opens when its ventricle falls to it, and the refilling follows it.
    pub fn beat_data(&self, k: usize, model: &HeartModel, offset_kpa: f64) -> (Recording, CycleSettings) {
        let b = self.beat(k);
        let s = &b.summary;
        let mut recording = b.recording.clone();
        recording.pressure_kpa.iter_mut().for_each(|p| *p -= offset_kpa);
        for signal in [&mut recording.lv_pressure, &mut recording.aortic_pressure].into_iter().flatten() {
            signal.values.iter_mut().for_each(|p| *p -= offset_kpa);
        }
        let atrial_pressure = recording.lv_pressure.as_ref().map(|lv| {
            let opening = s.filling_start_s;
            let mut table = vec![[opening, s.p_filling_start_kpa - offset_kpa]];
            let after = lv.time_s.iter().zip(&lv.values).filter(|(t, _)| **t > opening && **t < s.rr_s);
            table.extend(after.map(|(t, p)| [*t, *p]));
            let last = table[table.len() - 1][1];
            table.push([s.rr_s, last]);
            table
        });
        let refill_s = atrial_pressure.is_none().then_some(s.rr_s - s.filling_start_s);
        let cycle = CycleSettings {
            atrial_pressure,
            end_diastolic_pressure_kpa: s.edp_kpa - offset_kpa,
            aortic_opening_kpa: s.p_ejection_start_kpa - offset_kpa,
            mitral_opening_kpa: s.p_filling_start_kpa - offset_kpa,
            refill_s,
            max_time_s: model.cycle.max_time_s.max(s.rr_s + 0.5),
            ..model.cycle.clone()
        };
        (recording, cycle)
    }

    /// The fitted beats as one calibration of `model` (its passive part fitted) on the true
    /// pressure scale: the first beat's recording and cycle, the others as its family.
    pub fn beat_job(&self, model: &HeartModel, offset_kpa: f64) -> CalibrateJob {
        let (recording, cycle) = self.beat_data(self.beats[0], model, offset_kpa);
        let family = self.beats[1..].iter().map(|&k| self.beat_data(k, model, offset_kpa)).collect();
        let mut model = model.clone();
        model.cycle = cycle;
        CalibrateJob {
            model: CalibrationModel::Ventricle(Box::new(model)),
            parameters: self.parameters.clone(),
            data: DataSpec {
                recording: Some(format!("beat-{}.csv", self.beats[0])),
                compare: Some(Comparison::Series),
                weights: Default::default(),
                tip_deflection_m: None,
                filling: None,
                noise: self.noise.filter(|_| self.weights == Weighting::Noise),
                measurement: Some(crate::import::measurement(&self.imported.instruments)),
            },
            recording: Some(recording),
            family,
            optimiser: self.optimiser.clone(),
        }
    }

    /// The folder of the beats' stage: `beat-<k>`, or `beats-<k1>-<k2>…` for a family.
    pub fn beats_folder(&self) -> String {
        let names: Vec<String> = self.beats.iter().map(|k| k.to_string()).collect();
        format!("beat{}-{}", if self.beats.len() > 1 { "s" } else { "" }, names.join("-"))
    }
}

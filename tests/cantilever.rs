//! End to end: the shipped cantilever job through the coordinator library, checked against the
//! thesis's tip deflections (section 7.2) and for convergence under refinement.

use lvcal::{root, scratch};
use lvcal_coordinator::job::{self, Job};

#[test]
fn shipped_cantilever_job_matches_the_thesis_and_converges() {
    let Job::Cantilever(mut c) = job::load(&root().join("examples/cantilever.json")).unwrap() else {
        panic!("a cantilever job")
    };
    c.refinements = vec![[31, 4, 4]];
    let out = scratch("cantilever");
    lvcal_coordinator::run(&Job::Cantilever(c.clone()), &out, 2, &Default::default()).unwrap();
    let result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    let steps = result["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 4);
    let thesis = [0.455, 0.907, 1.350, 1.779];
    let coarse: Vec<f64> = steps.iter().map(|s| -s["tip_displacement_m"][2].as_f64().unwrap()).collect();
    let fine: Vec<f64> = result["refinements"][0]["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| -s["tip_displacement_m"][2].as_f64().unwrap())
        .collect();
    for k in 0..4 {
        assert_eq!(steps[k]["traction_pa"].as_f64().unwrap(), c.beam.tractions_pa[k]);
        // Within 4 % of the thesis's (coarser, stiffer) solution at the thesis's resolution.
        assert!(((coarse[k] - thesis[k]) / thesis[k]).abs() < 0.04, "step {k}: {} vs {}", coarse[k], thesis[k]);
        // Refinement softens the beam slightly and changes it by under 1.5 %.
        assert!(
            fine[k] > coarse[k] && (fine[k] - coarse[k]) / fine[k] < 0.015,
            "step {k}: {} -> {}",
            coarse[k],
            fine[k]
        );
    }
    // Geometric nonlinearity: deflection grows less than linearly with the load, and the tip
    // moves back towards the clamp.
    assert!(coarse[3] < 4.0 * coarse[0]);
    assert!(steps[3]["tip_displacement_m"][0].as_f64().unwrap() < -0.1);
}

/// Loads far below the model's rounding of 1 still converge, to the linear answer: the strain is
/// formed from the displacement gradient, not from F = I + H (where 1e-12 strains are lost and
/// Newton used to report "did not converge").
#[test]
fn tiny_loads_converge_to_the_linear_answer() {
    let Job::Cantilever(mut c) = job::load(&root().join("examples/cantilever.json")).unwrap() else {
        panic!("a cantilever job")
    };
    c.refinements.clear();
    c.reference_tip_deflection_m.clear();
    let mut compliance = |traction: f64| {
        c.beam.tractions_pa = vec![traction];
        let out = scratch(&format!("cantilever-tiny-{traction:e}"));
        lvcal_coordinator::run(&Job::Cantilever(c.clone()), &out, 1, &Default::default()).unwrap();
        let result: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
        -result["steps"][0]["tip_displacement_m"][2].as_f64().unwrap() / traction
    };
    let (tiny, small) = (compliance(1e-12), compliance(1e-6));
    assert!(tiny > 0.0 && ((tiny - small) / small).abs() < 1e-5, "{tiny} vs {small} m/Pa");
}

//! VTK XML UnstructuredGrid (`.vtu`, ASCII) of particles with point data, for ParaView.
//! Particles are vertex cells at their reference positions; apply "Warp By Vector" with
//! `displacement_mm` to see the deformed wall.

use lvcal_core::model::ventricle::ParticleField;
use std::fmt::Write;

fn vector_array(out: &mut String, name: &str, values: impl Iterator<Item = [f64; 3]>) {
    let _ = writeln!(out, r#"        <DataArray type="Float64" Name="{name}" NumberOfComponents="3" format="ascii">"#);
    for v in values {
        let _ = writeln!(out, "          {:e} {:e} {:e}", v[0], v[1], v[2]);
    }
    out.push_str("        </DataArray>\n");
}

fn scalar_array(out: &mut String, name: &str, values: impl Iterator<Item = f64>) {
    let _ = writeln!(out, r#"        <DataArray type="Float64" Name="{name}" format="ascii">"#);
    for v in values {
        let _ = writeln!(out, "          {v:e}");
    }
    out.push_str("        </DataArray>\n");
}

/// The `.vtu` text for the particle fields.
pub fn particles(fields: &[ParticleField]) -> String {
    let n = fields.len();
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <UnstructuredGrid>\n");
    let _ = writeln!(out, r#"    <Piece NumberOfPoints="{n}" NumberOfCells="{n}">"#);
    out.push_str("      <PointData Vectors=\"displacement_mm\">\n");
    vector_array(&mut out, "displacement_mm", fields.iter().map(|f| f.u));
    vector_array(&mut out, "fibre_direction", fields.iter().map(|f| f.fibre));
    scalar_array(&mut out, "fibre_strain", fields.iter().map(|f| f.fibre_strain));
    scalar_array(&mut out, "sarcomere_length_um", fields.iter().map(|f| f.sarcomere_length_um));
    scalar_array(&mut out, "fibre_stress_kPa", fields.iter().map(|f| f.fibre_stress_kpa));
    out.push_str("      </PointData>\n      <Points>\n");
    vector_array(&mut out, "position_mm", fields.iter().map(|f| f.x));
    out.push_str("      </Points>\n      <Cells>\n");
    let _ = writeln!(out, r#"        <DataArray type="Int64" Name="connectivity" format="ascii">"#);
    for i in 0..n {
        let _ = writeln!(out, "          {i}");
    }
    out.push_str("        </DataArray>\n");
    let _ = writeln!(out, r#"        <DataArray type="Int64" Name="offsets" format="ascii">"#);
    for i in 1..=n {
        let _ = writeln!(out, "          {i}");
    }
    out.push_str("        </DataArray>\n");
    let _ = writeln!(out, r#"        <DataArray type="UInt8" Name="types" format="ascii">"#);
    for _ in 0..n {
        out.push_str("          1\n");
    }
    out.push_str("        </DataArray>\n      </Cells>\n    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    out
}

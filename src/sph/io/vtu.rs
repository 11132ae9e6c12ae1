//! VTK XML UnstructuredGrid snapshots (one VTK_VERTEX cell per particle), written by hand in
//! ASCII so ParaView, pyvista and meshio read them without extra libraries. The simulated time
//! is stored as the field `TimeValue`, which ParaView uses for animations.

use std::fmt::Write;

use super::push_number;
use crate::sph::particles::Particles;

/// VTK cell type id of a vertex.
const VTK_VERTEX: u8 = 1;

/// Renders a `.vtu` document of `p` at time `time_s`.
pub fn render(p: &Particles, time_s: f64) -> String {
    let n = p.len();
    let mut s = String::with_capacity(n * 300 + 2048);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n<UnstructuredGrid>\n",
    );
    let _ = write!(
        s,
        "<FieldData>\n<DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" \
         format=\"ascii\">"
    );
    push_number(&mut s, time_s);
    s.push_str("</DataArray>\n</FieldData>\n");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    s.push_str("<Points>\n");
    vector(&mut s, "Points", &p.position_m);
    s.push_str("</Points>\n<Cells>\n");
    s.push_str("<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for i in 0..n {
        let _ = write!(s, "{i} ");
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for i in 1..=n {
        let _ = write!(s, "{i} ");
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..n {
        let _ = write!(s, "{VTK_VERTEX} ");
    }
    s.push_str("\n</DataArray>\n</Cells>\n<PointData Scalars=\"density\" Vectors=\"velocity\">\n");
    vector(&mut s, "velocity", &p.velocity_ms);
    scalar(&mut s, "mass", &p.mass_kg);
    scalar(&mut s, "density", &p.density_kgm3);
    scalar(&mut s, "pressure", &p.pressure_pa);
    scalar(&mut s, "internal_energy", &p.internal_energy_jkg);
    scalar(&mut s, "smoothing_length", &p.smoothing_length_m);
    s.push_str("<DataArray type=\"Int32\" Name=\"material\" format=\"ascii\">\n");
    for m in &p.material {
        let _ = write!(s, "{m} ");
    }
    s.push_str("\n</DataArray>\n");
    for f in &p.model_fields {
        scalar(&mut s, &f.name, &f.values);
    }
    s.push_str("</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

fn scalar(s: &mut String, name: &str, values: &[f64]) {
    let _ = writeln!(
        s,
        "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
    );
    for &v in values {
        push_number(s, v);
        s.push(' ');
    }
    s.push_str("\n</DataArray>\n");
}

fn vector(s: &mut String, name: &str, values: &[[f64; 3]]) {
    let _ = writeln!(
        s,
        "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
    );
    for v in values {
        for &c in v {
            push_number(s, c);
            s.push(' ');
        }
    }
    s.push_str("\n</DataArray>\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn document_structure() {
        let mut p = Particles::default();
        p.push([0.0, 1.0, 2.0], [3.0, 4.0, 5.0], 1.0, 2.0, 3.0, 0.5, 0);
        p.push([1.0, 1.0, 2.0], [0.0; 3], 1.0, 2.0, 3.0, 0.5, 1);
        let doc = render(&p, 0.125);
        assert!(doc.contains("<Piece NumberOfPoints=\"2\" NumberOfCells=\"2\">"));
        assert!(doc.contains(">0.125</DataArray>"));
        assert!(doc.contains("Name=\"offsets\" format=\"ascii\">\n1 2 \n"));
        assert!(doc.contains("Name=\"types\" format=\"ascii\">\n1 1 \n"));
        assert!(doc.contains("0 1 2 1 1 2 "));
        assert!(doc.contains("Name=\"material\" format=\"ascii\">\n0 1 \n"));
        // Balanced tags.
        for tag in [
            "VTKFile",
            "UnstructuredGrid",
            "Piece",
            "Points",
            "Cells",
            "PointData",
        ] {
            assert_eq!(
                doc.matches(&format!("<{tag}")).count(),
                doc.matches(&format!("</{tag}>")).count(),
                "{tag}"
            );
        }
    }
}

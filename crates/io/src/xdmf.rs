//! The XDMF sidecar of a 3D run (`run.xdmf` beside `run.h5`): a light XML description of the
//! box's uniform grid and of each snapshot as a hyperslab of `/fields/<name>`, which ParaView
//! and VisIt open directly (the XDMF3 reader) with the run's time series.

use crate::IoError;
use std::fmt::Write as _;
use std::path::Path;
use stresslet_model::Domain;

/// The XDMF document of a run on `domain` whose HDF5 file is `h5_name` (relative to the
/// sidecar), with fields `names` and snapshot times `times`; `None` unless the domain is a
/// box.
pub fn xdmf_document(
    h5_name: &str,
    domain: &Domain,
    names: &[&str],
    times: &[f64],
) -> Option<String> {
    if !matches!(domain, Domain::Box { .. }) {
        return None;
    }
    // x first; the document lists axes slowest (z) first
    let (n, l) = (domain.counts(), domain.lengths());
    let nt = times.len();
    let dims = format!("{} {} {}", n[2], n[1], n[0]);
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n");
    s.push_str("  <Grid Name=\"run\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
    for (i, t) in times.iter().enumerate() {
        let _ = writeln!(s, "   <Grid Name=\"snapshot {i}\" GridType=\"Uniform\">");
        let _ = writeln!(s, "    <Time Value=\"{t:?}\"/>");
        let _ = writeln!(
            s,
            "    <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"{dims}\"/>"
        );
        // origin and spacing, slowest axis (z) first
        let _ = writeln!(
            s,
            "    <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n     <DataItem Dimensions=\"3\" Format=\"XML\">0 0 0</DataItem>\n     <DataItem Dimensions=\"3\" Format=\"XML\">{:?} {:?} {:?}</DataItem>\n    </Geometry>",
            l[2] / n[2] as f64,
            l[1] / n[1] as f64,
            l[0] / n[0] as f64
        );
        for name in names {
            let _ = writeln!(
                s,
                "    <Attribute Name=\"{name}\" AttributeType=\"Scalar\" Center=\"Node\">\n     <DataItem ItemType=\"HyperSlab\" Dimensions=\"{dims}\" Type=\"HyperSlab\">\n      <DataItem Dimensions=\"3 4\" Format=\"XML\">{i} 0 0 0 1 1 1 1 1 {dims}</DataItem>\n      <DataItem Dimensions=\"{nt} {dims}\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">{h5_name}:/fields/{name}</DataItem>\n     </DataItem>\n    </Attribute>"
            );
        }
        s.push_str("   </Grid>\n");
    }
    s.push_str("  </Grid>\n </Domain>\n</Xdmf>\n");
    Some(s)
}

/// Writes the sidecar of a box run to `path` (a temporary name, then renamed: a reader never
/// sees half a document); does nothing for other domains.
///
/// # Errors
/// [`IoError::Os`] if the file cannot be written.
pub fn write_xdmf(
    path: &Path,
    h5_name: &str,
    domain: &Domain,
    names: &[&str],
    times: &[f64],
) -> Result<(), IoError> {
    let Some(doc) = xdmf_document(h5_name, domain, names, times) else {
        return Ok(());
    };
    crate::files::write_atomic(path, doc.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_run_has_one_uniform_grid_per_snapshot_and_a_line_none() {
        let d = Domain::Box {
            lx: 8.0,
            ly: 4.0,
            lz: 2.0,
            nx: 16,
            ny: 8,
            nz: 4,
        };
        let doc = xdmf_document("run.h5", &d, &["rho", "phi"], &[0.0, 0.5, 1.0]).expect("box");
        assert_eq!(doc.matches("GridType=\"Uniform\"").count(), 3);
        assert_eq!(doc.matches("<Attribute ").count(), 6);
        assert!(doc.contains("Dimensions=\"4 8 16\""));
        // spacing z, y, x
        assert!(doc.contains(">0.5 0.5 0.5<"));
        assert!(doc.contains("2 0 0 0 1 1 1 1 1 4 8 16"));
        assert!(doc.contains("Dimensions=\"3 4 8 16\""));
        assert!(doc.contains("run.h5:/fields/phi"));
        assert!(doc.contains("<Time Value=\"0.5\"/>"));
        assert!(
            xdmf_document("run.h5", &Domain::periodic_line(1.0, 8), &["phi"], &[0.0]).is_none()
        );
    }
}

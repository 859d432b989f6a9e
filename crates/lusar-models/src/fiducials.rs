//! The phantom's registration fiducials: spheres whose centres are known in phantom coordinates.
//!
//! Tracking finds their centres in both images, triangulates them and registers the model to them (absolute
//! orientation), which gives `camera_from_phantom`. Registration needs at least three non-collinear centres; with
//! the paper's four, the fiducial registration error (FRE) has `3n − 6 = 6`
//! residual degrees of freedom, so FRE is a check on the triangulation.
//!
//! ## The paper's phantom ([`PhantomFiducials::paper`])
//! The paper uses four fiducials on its triple N-wire phantom but does not give their positions. The preset puts
//! four spheres of [`PAPER_FIDUCIAL_DIAMETER_MM`] on the phantom's top frame (80 mm along x, up to 60 mm along y),
//! one raised, so that the four centres are not coplanar (a better-conditioned registration than a flat square),
//! and in no symmetric layout: automatic matching assigns detected centres to fiducials by their distances and the
//! FRE of the rigid fit, so every relabelling must fit badly. The corners of an 80 x 60 mm rectangle with one raised
//! by 10 mm (this preset's first version) are a skew quadrilateral with a near two-fold symmetry: two relabellings
//! fit with an FRE of only 0.40 mm, below the narrow rig's triangulation error, and the match was ambiguous on the
//! virtual lab's renders. In this layout the best relabelling's FRE is 6.5 mm and the six distances differ by at
//! least 3.9 mm. The phantom's N-wires are defined in the same frame (`lusar_ultrasound`'s phantom definition).

use nalgebra::{Matrix3, Point3};

use crate::error::{ModelsError, Result};

/// Fewest fiducials that fix a rigid pose.
pub(crate) const MIN_FIDUCIALS: usize = 3;
/// Centred fiducial spread (mm, the second singular value of the centred positions): below this the set is too
/// nearly collinear for the rotation about its line to be determined.
pub(crate) const MIN_SPREAD_MM: f64 = 1.0;
/// Diameter (mm) of the preset's spherical fiducials.
pub const PAPER_FIDUCIAL_DIAMETER_MM: f64 = 6.0;
/// The preset's fiducial centres (mm, phantom frame): an irregular quadrilateral on the 80 x 60 mm top frame, the
/// fourth raised 10 mm (see the module doc for why not a rectangle).
pub const PAPER_FIDUCIAL_CENTRES_MM: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [80.0, 0.0, 0.0],
    [65.0, 60.0, 0.0],
    [0.0, 45.0, -10.0],
];

/// One spherical fiducial.
#[derive(Clone, Debug, PartialEq)]
pub struct Fiducial {
    /// Its name (unique in the set), e.g. `"F1"`.
    pub name: String,
    /// Its centre in phantom coordinates (mm).
    pub position: Point3<f64>,
}

/// The phantom's fiducials.
#[derive(Clone, Debug, PartialEq)]
pub struct PhantomFiducials {
    /// The set's name (for messages and files).
    pub name: String,
    /// Diameter of each sphere (mm).
    pub diameter_mm: f64,
    /// The fiducials, in order.
    pub fiducials: Vec<Fiducial>,
}

impl PhantomFiducials {
    /// Checks the set: enough fiducials, unique names, finite positions, spheres that do not overlap, not collinear.
    pub fn validate(&self) -> Result<()> {
        let bad = |message: String| {
            Err(ModelsError::InvalidModel {
                model: self.name.clone(),
                message,
            })
        };
        if !(self.diameter_mm > 0.0 && self.diameter_mm.is_finite()) {
            return bad(format!("diameter {} mm is not positive", self.diameter_mm));
        }
        if self.fiducials.len() < MIN_FIDUCIALS {
            return bad(format!(
                "{} fiducials; a rigid registration needs at least {MIN_FIDUCIALS}",
                self.fiducials.len()
            ));
        }
        for (i, f) in self.fiducials.iter().enumerate() {
            if !f.position.coords.iter().all(|x| x.is_finite()) {
                return bad(format!("fiducial `{}` has a non-finite position", f.name));
            }
            for g in &self.fiducials[..i] {
                if g.name == f.name {
                    return bad(format!("two fiducials are named `{}`", f.name));
                }
                let d = (f.position - g.position).norm();
                if d < self.diameter_mm {
                    return bad(format!(
                        "fiducials `{}` and `{}` are {d:.3} mm apart, closer than their diameter",
                        g.name, f.name
                    ));
                }
            }
        }
        let n = self.fiducials.len() as f64;
        let centroid = self
            .fiducials
            .iter()
            .fold(Point3::origin().coords, |s, f| s + f.position.coords)
            / n;
        let scatter = self.fiducials.iter().fold(Matrix3::zeros(), |s, f| {
            let d = f.position.coords - centroid;
            s + d * d.transpose()
        });
        let mut sv = scatter.symmetric_eigenvalues();
        sv.as_mut_slice()
            .sort_by(|a, b| b.partial_cmp(a).unwrap_or(std::cmp::Ordering::Equal));
        if sv[1].max(0.0).sqrt() < MIN_SPREAD_MM {
            return bad(format!(
                "the fiducials are collinear (spread {:.3} mm across their line, need {MIN_SPREAD_MM})",
                sv[1].max(0.0).sqrt()
            ));
        }
        Ok(())
    }

    /// The centres, in order.
    pub fn positions(&self) -> Vec<Point3<f64>> {
        self.fiducials.iter().map(|f| f.position).collect()
    }

    /// The preset of four fiducials (see the module doc).
    pub fn paper() -> Self {
        Self {
            name: "triple N-wire phantom fiducials (paper preset)".into(),
            diameter_mm: PAPER_FIDUCIAL_DIAMETER_MM,
            fiducials: PAPER_FIDUCIAL_CENTRES_MM
                .iter()
                .enumerate()
                .map(|(i, p)| Fiducial {
                    name: format!("F{}", i + 1),
                    position: Point3::from(*p),
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preset_is_valid() {
        let f = PhantomFiducials::paper();
        f.validate().unwrap();
        assert_eq!(f.fiducials.len(), PAPER_FIDUCIAL_CENTRES_MM.len());
        assert_eq!(f.diameter_mm, PAPER_FIDUCIAL_DIAMETER_MM);
        assert_eq!(f.fiducials[3].name, "F4");
        assert_eq!(f.fiducials[3].position, Point3::new(0.0, 45.0, -10.0));
        let names: std::collections::BTreeSet<&str> =
            f.fiducials.iter().map(|x| x.name.as_str()).collect();
        assert_eq!(names.len(), f.fiducials.len(), "names are unique");
    }

    #[test]
    fn bad_sets_are_refused() {
        let mut f = PhantomFiducials::paper();
        f.fiducials.truncate(2);
        assert!(f.validate().unwrap_err().to_string().contains("at least 3"));

        let mut f = PhantomFiducials::paper();
        for (i, x) in f.fiducials.iter_mut().enumerate() {
            x.position = Point3::new(20.0 * i as f64, 0.0, 0.0);
        }
        assert!(f.validate().unwrap_err().to_string().contains("collinear"));

        let mut f = PhantomFiducials::paper();
        f.fiducials[1].position = Point3::new(1.0, 0.0, 0.0);
        assert!(f.validate().unwrap_err().to_string().contains("closer"));

        let mut f = PhantomFiducials::paper();
        f.fiducials[1].name = "F1".into();
        assert!(f.validate().unwrap_err().to_string().contains("named"));

        let mut f = PhantomFiducials::paper();
        f.diameter_mm = 0.0;
        assert!(f.validate().is_err());
    }
}

//! The lab's probe rendered through any stereo rig at any pose: for tests and benchmarks that bring their own rig
//! (a calibration read from a file, a rig with round numbers) instead of one of the apparatus's.
//!
//! The scene is the one a dataset frame has ([`crate::scene::probe_scene`]: the probe's body with its marker faces
//! and tape, optionally the phantom's fiducials), rendered by the same renderer ([`crate::render::camera::render`])
//! with the given [`Exposure`]. Poses are `camera_from_probe` and `camera_from_phantom` in the rig's left camera
//! frame; the right image sees them at `right_from_left · camera_from_*`. The noise of the left and right images is
//! seeded by `seed_for(seed, "left")` and `(seed, "right")`, so the same seed gives the same bytes.

use lusar_camera::StereoRig;
use nalgebra::Isometry3;

use crate::error::Result;
use crate::frame::GreyFrame;
use crate::lab::{Lab, RigRays, seed_for};
use crate::poses::RigCameras;
use crate::render::camera::{Exposure, render};
use crate::scene::probe_scene;

/// A stereo rig with its per-pixel rays (computed once) and the exposure of its images.
#[derive(Clone, Debug)]
pub struct PairRenderer {
    cams: RigCameras,
    rays: RigRays,
    exposure: Exposure,
}

impl PairRenderer {
    /// A renderer for `rig`'s two cameras, exposing as `exposure` (e.g. [`Lab::exposure`] of a rig spec with the
    /// same optics).
    pub fn new(rig: &StereoRig, exposure: Exposure) -> Result<Self> {
        let cams = RigCameras {
            left: rig.left.clone(),
            right: rig.right.clone(),
            right_from_left: rig.right_from_left,
        };
        let rays = RigRays::new(&cams)?;
        Ok(Self {
            cams,
            rays,
            exposure,
        })
    }

    /// The exposure used.
    pub fn exposure(&self) -> &Exposure {
        &self.exposure
    }

    /// The left and right images of the lab's probe at `camera_from_probe`, with the phantom's fiducials at
    /// `camera_from_phantom` if given (see the module doc for the frames and the seeds).
    pub fn render_probe(
        &self,
        lab: &Lab,
        camera_from_probe: &Isometry3<f64>,
        camera_from_phantom: Option<&Isometry3<f64>>,
        seed: u64,
    ) -> Result<(GreyFrame, GreyFrame)> {
        let a = &lab.apparatus;
        let m = &lab.models;
        let rl = self.cams.right_from_left;
        let right_from_phantom = camera_from_phantom.map(|p| rl * p);
        let scene = |from_probe: &Isometry3<f64>, from_phantom: Option<&Isometry3<f64>>| {
            probe_scene(
                &a.probe,
                &m.marker,
                from_phantom.map(|p| (&m.fiducials, p)),
                &a.imaging,
                from_probe,
            )
        };
        let left = render(
            &scene(camera_from_probe, camera_from_phantom),
            &self.cams.left,
            &self.rays.left,
            &self.exposure,
            seed_for(seed, "left"),
        )?;
        let right = render(
            &scene(&(rl * camera_from_probe), right_from_phantom.as_ref()),
            &self.cams.right,
            &self.rays.right,
            &self.exposure,
            seed_for(seed, "right"),
        )?;
        Ok((left, right))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::RigSpec;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    /// The same seed gives the same bytes, another seed other noise, and the probe is drawn where it is.
    #[test]
    fn pairs_are_reproducible_and_show_the_probe() {
        let lab = Lab::paper().unwrap();
        let spec = RigSpec::narrow(110.0);
        let rig = spec.stereo().unwrap();
        let r = PairRenderer::new(&rig, lab.exposure(&spec)).unwrap();
        let pose = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 110.0),
            UnitQuaternion::from_scaled_axis(Vector3::new(0.1, 0.0, 0.2)),
        );
        let a = r.render_probe(&lab, &pose, None, 1).unwrap();
        assert_eq!(a, r.render_probe(&lab, &pose, None, 1).unwrap());
        let b = r.render_probe(&lab, &pose, None, 2).unwrap();
        assert_ne!(a.0, b.0);
        assert_ne!(a.1, b.1);
        // The strips' dark and bright squares: a wide spread of grey levels around the image centre (the probe is on
        // the optical axis), none in an image of the background alone.
        let spread = |f: &GreyFrame| {
            let (w, h) = (f.width() as usize, f.height() as usize);
            let (mut lo, mut hi) = (u8::MAX, u8::MIN);
            for v in h / 2 - 40..h / 2 + 40 {
                for u in w / 2 - 60..w / 2 + 60 {
                    let g = f.data()[v * w + u];
                    lo = lo.min(g);
                    hi = hi.max(g);
                }
            }
            hi - lo
        };
        assert!(spread(&a.0) > 100 && spread(&a.1) > 100);
        let away = Isometry3::translation(0.0, 0.0, -500.0);
        let empty = r.render_probe(&lab, &away, None, 1).unwrap();
        assert!(spread(&empty.0) < 60, "{}", spread(&empty.0));
    }
}

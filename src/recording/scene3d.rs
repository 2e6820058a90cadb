//! The simulated scene in 3D: every body with its geoms at their poses, the spoon tip's
//! path, the true and the observed mouth, contacts and the force on the utensil.

use super::execution::{TIMELINE, prefix};
use feedlab_sim::execution::{Observer, SampleView};
use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_model::{MjtGeomBase, MjtObjBase};
use rerun::RecordingStream;

/// Arrow length per newton of utensil force, m.
const ARROW_M_PER_N: f32 = 0.02;

/// Logs the scene of one execution as it is simulated.
pub struct SceneLogger {
    stream: RecordingStream,
    root: String,
    path: Vec<[f32; 3]>,
    geometry_logged: bool,
    /// The first logging error, reported once the simulation is done.
    pub error: Option<rerun::RecordingStreamError>,
}

impl SceneLogger {
    /// A logger for execution `execution_id` into `stream`.
    pub fn new(stream: &RecordingStream, execution_id: u32) -> Self {
        SceneLogger {
            stream: stream.clone(),
            root: format!("{}/world", prefix(execution_id)),
            path: Vec::new(),
            geometry_logged: false,
            error: None,
        }
    }

    fn body_path(&self, model: &MjModel, body: usize) -> String {
        let name = model.id_to_name(MjtObjBase::mjOBJ_BODY, body).filter(|n| !n.is_empty());
        match name {
            Some(n) => format!("{}/bodies/{n}", self.root),
            None => format!("{}/bodies/body_{body}", self.root),
        }
    }

    fn log_geometry(&self, model: &MjModel) -> Result<(), rerun::RecordingStreamError> {
        for g in 0..model.ffi().ngeom as usize {
            let body = model.geom_bodyid()[g] as usize;
            let name = model.id_to_name(MjtObjBase::mjOBJ_GEOM, g).filter(|n| !n.is_empty()).map_or(format!("geom_{g}"), str::to_string);
            let path = format!("{}/{name}", self.body_path(model, body));
            let [px, py, pz] = model.geom_pos()[g].map(|v| v as f32);
            let [w, x, y, z] = model.geom_quat()[g].map(|v| v as f32);
            self.stream.log_static(
                path.clone(),
                &rerun::Transform3D::from_translation_rotation([px, py, pz], rerun::Quaternion::from_xyzw([x, y, z, w])),
            )?;
            let size = model.geom_size()[g].map(|v| v as f32);
            let [r, gr, b, a] = model.geom_rgba()[g];
            let colour = rerun::Color::from_unmultiplied_rgba((r * 255.0) as u8, (gr * 255.0) as u8, (b * 255.0) as u8, (a * 255.0) as u8);
            match model.geom_type()[g] {
                MjtGeomBase::mjGEOM_SPHERE => {
                    self.stream.log_static(path, &rerun::Ellipsoids3D::from_radii([size[0]]).with_colors([colour]))?
                }
                MjtGeomBase::mjGEOM_ELLIPSOID => {
                    self.stream.log_static(path, &rerun::Ellipsoids3D::from_half_sizes([size]).with_colors([colour]))?
                }
                // MuJoCo capsules are centred on their frame; Rerun's start at it.
                MjtGeomBase::mjGEOM_CAPSULE => self.stream.log_static(
                    path,
                    &rerun::Capsules3D::from_lengths_and_radii([2.0 * size[1]], [size[0]])
                        .with_translations([[0.0, 0.0, -size[1]]])
                        .with_colors([colour]),
                )?,
                MjtGeomBase::mjGEOM_CYLINDER => self
                    .stream
                    .log_static(path, &rerun::Cylinders3D::from_lengths_and_radii([2.0 * size[1]], [size[0]]).with_colors([colour]))?,
                MjtGeomBase::mjGEOM_BOX => self.stream.log_static(path, &rerun::Boxes3D::from_half_sizes([size]).with_colors([colour]))?,
                // A plane is infinite to MuJoCo; shown as a patch around the scene, so the
                // view frames the scene rather than the plane's nominal extent.
                MjtGeomBase::mjGEOM_PLANE => self.stream.log_static(
                    path,
                    &rerun::Boxes3D::from_half_sizes([[size[0].min(PLANE_HALF_M), size[1].min(PLANE_HALF_M), 0.0005]])
                        .with_colors([colour]),
                )?,
                _ => {}
            }
        }
        Ok(())
    }

    fn log_sample(&mut self, view: &SampleView<'_, '_>) -> Result<(), rerun::RecordingStreamError> {
        let data = view.data;
        let model = data.model();
        if !self.geometry_logged {
            self.log_geometry(model)?;
            self.geometry_logged = true;
        }
        self.stream.set_duration_secs(TIMELINE, view.sample.time_s);
        for body in 1..model.ffi().nbody as usize {
            let [x, y, z] = data.xpos()[body].map(|v| v as f32);
            let [qw, qx, qy, qz] = data.xquat()[body].map(|v| v as f32);
            let transform = if parked(model, data, body) {
                // Out of sight, and out of the view's bounds, which would otherwise reach
                // to where the scene parks it and frame the robot from metres away.
                rerun::Transform3D::from_scale(0.0)
            } else {
                rerun::Transform3D::from_translation_rotation([x, y, z], rerun::Quaternion::from_xyzw([qx, qy, qz, qw]))
            };
            self.stream.log(self.body_path(model, body), &transform)?;
        }
        let f32s = |v: [f64; 3]| v.map(|c| c as f32);
        let tip = f32s(data.site_xpos()[view.ids.spoon_tip]);
        self.path.push(tip);
        self.stream.log(format!("{}/spoon_tip_path", self.root), &rerun::LineStrips3D::new([self.path.clone()]).with_radii([0.002]))?;
        self.stream.log(
            format!("{}/mouth_true", self.root),
            &rerun::Points3D::new([f32s(view.true_mouth_m)]).with_radii([0.006]).with_colors([rerun::Color::from_rgb(0, 200, 0)]),
        )?;
        self.stream.log(
            format!("{}/mouth_estimate", self.root),
            &rerun::Points3D::new([f32s(view.estimate_m)]).with_radii([0.006]).with_colors([rerun::Color::from_rgb(230, 120, 0)]),
        )?;
        let contacts: Vec<[f32; 3]> = data.contact().iter().map(|c| c.pos.map(|v| v as f32)).collect();
        self.stream.log(format!("{}/contacts", self.root), &rerun::Points3D::new(contacts).with_radii([0.004]))?;
        let origin = f32s(data.site_xpos()[view.ids.ft_site]);
        let force = f32s(view.ft_force_world_n).map(|v| v * ARROW_M_PER_N);
        self.stream.log(
            format!("{}/utensil_force", self.root),
            &rerun::Arrows3D::from_vectors([force]).with_origins([origin]).with_colors([rerun::Color::from_rgb(220, 30, 30)]),
        )?;
        Ok(())
    }
}

/// Half the side of the patch a plane is shown as, m.
const PLANE_HALF_M: f32 = 1.2;

/// Whether `body` is a mocap body still where the model parks it (an obstacle an anomaly
/// has not placed yet).
fn parked(model: &MjModel, data: &MjData<&MjModel>, body: usize) -> bool {
    usize::try_from(model.body_mocapid()[body]).is_ok_and(|m| data.mocap_pos()[m] == model.body_pos()[body])
}

impl Observer for SceneLogger {
    fn sample(&mut self, view: &SampleView<'_, '_>) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.log_sample(view) {
            self.error = Some(e);
        }
    }
}

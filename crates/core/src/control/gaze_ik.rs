//! Inverse-kinematics gaze control on a virtual linkage (Section II-C, eqs. 3–4, Fig. 3;
//! SPEC §2.4).
//!
//! The head chain is extended by a virtual prismatic joint along the camera's optical axis
//! whose end is the fixation point `x = p_cam + λ·z_cam`. The task is that point (3-D); the
//! unknowns are the IK joints (controlled joints, eye-pan followers excepted) plus `λ̇`.
//! Among the solutions of `J·q̇ = ẋ_des` we take the one minimising
//! `‖W_f·ω_cam‖² + ‖W_h·q̇‖²` (a weighted, damped pseudo-inverse): small camera rotation
//! means small optical flow everywhere in the image, small neck velocity means the light
//! eyes do the fast work. Joint-limit avoidance acts in the null space of the task.
//!
//! `λ` is not integrated: at each step it is the projection of the target fixation point on
//! the line of sight, so it cannot drift; the error `x_des − x` is then the gaze error,
//! orthogonal to the line of sight.

use super::error::ControlError;
use crate::kinematics::Data;
use crate::model::JointType;
use crate::robot::{Robot, Role};
use nalgebra::{Isometry3, Matrix3, SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

/// The largest number of IK unknowns (IK joints + the virtual joint).
pub const MAX_IK: usize = 12;

type Mat = SMatrix<f64, MAX_IK, MAX_IK>;
type Jac = SMatrix<f64, 3, MAX_IK>;
type Vec12 = SVector<f64, MAX_IK>;

/// The IK's gains and weights (eqs. 3–4), with the paper's values as defaults. Part of
/// [`super::ControllerConfig`], whose `[controller]` table holds these keys flat.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(default)]
pub struct GazeIkParams {
    /// IK feedback gain `K_p` of eq. (3) (1/s). Paper: 0 (pure stabilization); > 0 gives
    /// drift correction and voluntary gaze shifts.
    pub kp: f64,
    /// IK weight of the camera angular velocity (s/rad) in the redundancy cost (SPEC §2.4).
    pub w_camera: f64,
    /// IK weight of neck joint velocities (s/rad).
    pub w_neck: f64,
    /// IK weight of eye joint velocities (s/rad): small, so the light eyes do the fast work.
    pub w_eye: f64,
    /// IK weight of the virtual prismatic joint's velocity (s/m): small, so the fixation
    /// distance adapts freely.
    pub w_virtual: f64,
    /// Damping of the pseudo-inverse (m/s): regularises near-singular gaze geometry.
    pub damping: f64,
    /// Gain of the null-space joint-limit avoidance (rad/s per unit of normalised offset).
    pub k_joint_limits: f64,
}

impl Default for GazeIkParams {
    fn default() -> Self {
        GazeIkParams {
            kp: 0.0,
            w_camera: 1.0,
            w_neck: 0.3,
            w_eye: 0.05,
            w_virtual: 0.01,
            damping: 1e-3,
            k_joint_limits: 0.2,
        }
    }
}

/// What one IK step computed, for diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GazeIkOutput {
    /// Current fixation point `x` (controller's frame, m).
    pub fixation_point: Vector3<f64>,
    /// Distance `λ` along the line of sight (m).
    pub lambda: f64,
    /// Feed-forward `ẋ_FF` (m/s): minus the fixation-point velocity caused by known joints
    /// the IK does not drive.
    pub x_dot_ff: Vector3<f64>,
    /// `ẋ_des` of eq. (3) (m/s).
    pub x_dot_des: Vector3<f64>,
    /// `λ̇` of the solution (m/s).
    pub lambda_dot: f64,
}

impl GazeIkOutput {
    /// The fixation point without the IK: `target` projected on the camera's line of sight
    /// (λ at least 5 cm), the velocities zero. Keeps λ current for the forward model (eq. 7)
    /// and the logs when the IK does not run.
    pub fn along_line_of_sight(camera: &Isometry3<f64>, target: &Vector3<f64>) -> GazeIkOutput {
        let p = camera.translation.vector;
        let zc = camera.rotation * Vector3::z();
        let lambda = (target - p).dot(&zc).max(0.05);
        GazeIkOutput {
            fixation_point: p + zc * lambda,
            lambda,
            ..GazeIkOutput::default()
        }
    }
}

/// The IK gaze controller; allocation-free after construction.
#[derive(Debug, Clone)]
pub struct GazeIk {
    /// `q` indices of the IK joints.
    vars: Vec<usize>,
    /// Per IK joint: the model joint index.
    joint_of: Vec<usize>,
    /// Per IK joint: the velocity weight.
    weight: Vec<f64>,
    /// Known joints that move the camera but are not IK joints (feed-forward sources).
    ff_sources: Vec<usize>,
    params: GazeIkParams,
}

impl GazeIk {
    /// Sets up the IK for `robot`. Fails if the robot has more controlled joints than
    /// [`MAX_IK`] − 1.
    pub fn new(robot: &Robot, params: GazeIkParams) -> Result<GazeIk, ControlError> {
        let vars: Vec<usize> = robot
            .controlled
            .iter()
            .copied()
            .filter(|&qi| robot.joints[qi].role != Role::EyePanFollower)
            .filter(|&qi| robot.model.moves_link(qi, robot.camera_link))
            .collect();
        if vars.len() + 1 > MAX_IK {
            return Err(ControlError::TooManyIkJoints {
                robot: robot.name.clone(),
                joints: vars.len(),
                max: MAX_IK - 1,
            });
        }
        let weight = vars
            .iter()
            .map(|&qi| match robot.joints[qi].role {
                Role::EyeTilt | Role::EyePan => params.w_eye,
                _ => params.w_neck,
            })
            .collect();
        let ff_sources = (0..robot.nq())
            .filter(|qi| !vars.contains(qi))
            .filter(|&qi| robot.joints[qi].role.is_known())
            .filter(|&qi| robot.model.moves_link(qi, robot.camera_link))
            .collect();
        Ok(GazeIk {
            joint_of: vars.iter().map(|&qi| robot.model.q_joints[qi]).collect(),
            vars,
            weight,
            ff_sources,
            params,
        })
    }

    /// The `q` indices of the IK joints.
    pub fn joints(&self) -> &[usize] {
        &self.vars
    }

    /// Velocity of the point `x` rigidly attached to the camera caused by a unit velocity of
    /// joint `ji` (world frame), and the camera angular velocity it causes.
    fn column(
        robot: &Robot,
        data: &Data,
        ji: usize,
        x: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let joint = &robot.model.joints[ji];
        let axis = data.joint_axis[ji];
        match joint.kind {
            JointType::Prismatic => (axis, Vector3::zeros()),
            _ => {
                let origin = data.link_pose[joint.child_link].translation.vector;
                (axis.cross(&(x - origin)), axis)
            }
        }
    }

    /// Eqs. (3)–(4): joint velocities of the IK joints (written into `qd_out`, model order,
    /// other entries untouched) that keep the fixation point on `target`, given the
    /// forward pass `data` at the encoder state (`q`, `qd`). Returns `None` if the solve
    /// failed (non-finite data); `qd_out` is then untouched.
    pub fn solve(
        &self,
        robot: &Robot,
        data: &Data,
        q: &[f64],
        qd: &[f64],
        target: &Vector3<f64>,
        qd_out: &mut [f64],
    ) -> Option<GazeIkOutput> {
        let p = &self.params;
        let cam = data.link_pose[robot.camera_link];
        let p_cam = cam.translation.vector;
        let z_cam = cam.rotation * Vector3::z();
        let lambda = (target - p_cam).dot(&z_cam).max(0.05);
        let x = p_cam + z_cam * lambda;

        let mut x_dot_ff = Vector3::zeros();
        for &qi in &self.ff_sources {
            let (lin, _) = Self::column(robot, data, robot.model.q_joints[qi], &x);
            x_dot_ff -= lin * qd[qi];
        }
        let x_dot_des = (target - x) * p.kp + x_dot_ff;

        // Task Jacobian (3×n) and camera angular Jacobian (3×n); padding stays zero.
        let n = self.vars.len() + 1;
        let mut jx = Jac::zeros();
        let mut jw = Jac::zeros();
        for (k, &ji) in self.joint_of.iter().enumerate() {
            let (lin, ang) = Self::column(robot, data, ji, &x);
            jx.set_column(k, &lin);
            jw.set_column(k, &ang);
        }
        jx.set_column(n - 1, &z_cam);

        // Cost M = W_f²·JωᵀJω + diag(W_h²); padding is the identity (decoupled, zero).
        let mut m: Mat = jw.transpose() * jw * (p.w_camera * p.w_camera);
        for k in 0..MAX_IK {
            let w = if k < n - 1 {
                self.weight[k]
            } else if k == n - 1 {
                p.w_virtual
            } else {
                1.0
            };
            m[(k, k)] += w * w;
        }
        let chol = m.cholesky()?;
        // Y = M⁻¹ Jᵀ (n×3), S = J Y + μ² I.
        let y: SMatrix<f64, MAX_IK, 3> = chol.solve(&jx.transpose());
        let s: Matrix3<f64> = jx * y + Matrix3::identity() * (p.damping * p.damping);
        let s_inv = s.try_inverse()?;
        let gain = y * s_inv; // the weighted damped pseudo-inverse J⁺ (n×3)
        let mut sol: Vec12 = gain * x_dot_des;

        // Null space: q̇₀ = −k ∇H, H = Σ ((q − mid)/range)², projected by I − J⁺J.
        if p.k_joint_limits > 0.0 {
            let mut q0 = Vec12::zeros();
            for (k, &qi) in self.vars.iter().enumerate() {
                let (lo, hi) = robot.model.q_limits(qi);
                if lo.is_finite() && hi.is_finite() && hi > lo {
                    let mid = 0.5 * (lo + hi);
                    let half = 0.5 * (hi - lo);
                    q0[k] = -p.k_joint_limits * (q[qi] - mid) / half;
                }
            }
            let projected = q0 - gain * (jx * q0);
            sol += projected;
        }
        if !sol.iter().all(|v| v.is_finite()) {
            return None;
        }
        for (k, &qi) in self.vars.iter().enumerate() {
            qd_out[qi] = sol[k];
        }
        Some(GazeIkOutput {
            fixation_point: x,
            lambda,
            x_dot_ff,
            x_dot_des,
            lambda_dot: sol[n - 1],
        })
    }
}

//! A renderer-free evaluation camera: the slip and the image motion computed exactly from
//! the camera poses, with the whole scene taken as the TV plane (its content moving with the
//! External Target perturbation). It is the planar-scene ground truth of eq. (9), used for
//! quick runs and tests; the rendered camera with Farnebäck flow is the paper's measure.

use super::EvaluationCamera;
use crate::sensors::{
    CaptureRequest, FrameInfo, GeometricSlip, NearestView, SlipEstimate, SlipSource,
};
use crate::world::CameraView;
use gazestab_core::robot::Intrinsics;
use nalgebra::{Point3, Vector3};

/// Grid of sample pixels per side of the central window.
const GRID: usize = 16;

/// See the module documentation.
#[derive(Debug, Clone)]
pub struct GeometricCamera {
    intrinsics: Intrinsics,
    slip: GeometricSlip,
    current: NearestView,
    previous: Option<CameraView>,
    metrics: Vec<(f64, f64)>,
}

impl GeometricCamera {
    /// A camera with the robot's intrinsics.
    pub fn new(intrinsics: Intrinsics) -> GeometricCamera {
        GeometricCamera {
            intrinsics,
            slip: GeometricSlip::new(),
            current: NearestView::new(),
            previous: None,
            metrics: Vec::with_capacity(16),
        }
    }

    /// φ_rmse (deg/s) between two views: the RMS image speed over a grid covering the
    /// centred window of half the width and height (eq. 9), in angle per second
    /// (displacement / focal length / frame interval).
    pub fn phi_rmse(&self, prev: &CameraView, next: &CameraView) -> Option<f64> {
        let dt = next.t - prev.t;
        if dt.is_nan() || dt <= 0.0 {
            return None;
        }
        let k = &self.intrinsics;
        let tv = &prev.tv;
        let (w, h) = (k.width as f64, k.height as f64);
        let mut acc = 0.0;
        let mut n = 0usize;
        let shift = tv.right * (next.target_offset_m[0] - prev.target_offset_m[0])
            + tv.up * (next.target_offset_m[1] - prev.target_offset_m[1]);
        for j in 0..GRID {
            for i in 0..GRID {
                let u = w / 4.0 + (i as f64 + 0.5) * (w / 2.0) / GRID as f64;
                let v = h / 4.0 + (j as f64 + 0.5) * (h / 2.0) / GRID as f64;
                let ray_cam = Vector3::new((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
                let origin = prev.world_from_camera.translation.vector;
                let ray = prev.world_from_camera.rotation * ray_cam;
                let denom = ray.dot(&tv.normal);
                if denom >= -1e-12 {
                    continue;
                }
                let s = (tv.centre.coords - origin).dot(&tv.normal) / denom;
                if s <= 0.0 {
                    continue;
                }
                let p = Point3::from(origin + ray * s + shift);
                let pc = next.world_from_camera.inverse_transform_point(&p);
                if pc.z <= 1e-9 {
                    continue;
                }
                let (u1, v1) = (k.cx + k.fx * pc.x / pc.z, k.cy + k.fy * pc.y / pc.z);
                acc += (u1 - u).powi(2) + (v1 - v).powi(2);
                n += 1;
            }
        }
        if n == 0 {
            return None;
        }
        let rms_px = (acc / n as f64).sqrt();
        Some((rms_px / k.fx / dt).to_degrees())
    }
}

impl SlipSource for GeometricCamera {
    fn capture(&mut self, request: &CaptureRequest, view: &CameraView) {
        self.slip.capture(request, view);
        self.current.offer(request, view);
    }

    fn frame_complete(&mut self, frame: &FrameInfo) -> Option<SlipEstimate> {
        if let Some(next) = self.current.take() {
            if let Some(prev) = self.previous {
                if let Some(phi) = self.phi_rmse(&prev, &next) {
                    self.metrics.push((frame.t, phi));
                }
            }
            self.previous = Some(next);
        }
        self.slip.frame_complete(frame)
    }
}

impl EvaluationCamera for GeometricCamera {
    fn drain_frame_metrics(&mut self, out: &mut Vec<(f64, f64)>) {
        out.append(&mut self.metrics);
    }

    fn metric_name(&self) -> String {
        "geometric (exact image motion of a planar scene at the TV)".into()
    }

    fn vision_parameters(&self) -> serde_json::Value {
        serde_json::json!({
            "eq9_flow": "exact image motion of the TV plane (no optical flow)",
            "slip": "exact image-centre motion of the TV plane (no optical flow)",
        })
    }
}

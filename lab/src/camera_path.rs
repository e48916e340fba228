//! Camera animations for temporal-stability measurements: a slow sub-pixel pan and a
//! slow orbit. Frame 0 is always the start camera.
//!
//! A pixel's footprint at the target's distance `d` is `2 d tan(fov_y / 2) / height`
//! world units (pixels are square, so this holds across too). The pan translates eye
//! and target together by a multiple of it per frame, so everything at the target's
//! depth moves across the image by exactly the stated number of pixels a frame (nearer
//! points more, farther points less: parallax).

use glam::{Quat, Vec2, Vec3};

use quadraster::name::{Named, UnknownName};
use quadraster::scene::Camera;

/// The named camera paths, as the CLI's `--path` takes them: each is the slow form
/// of its [`CameraPath`] ([`CameraPath::slow`]).
///
/// ```
/// use quadraster_lab::camera_path::PathKind;
/// assert_eq!("orbit".parse::<PathKind>(), Ok(PathKind::Orbit));
/// let e = "zoom".parse::<PathKind>().unwrap_err().to_string();
/// assert_eq!(e, r#"unknown camera path "zoom" (one of: pan, orbit)"#);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathKind {
    /// [`CameraPath::slow_pan`].
    Pan,
    /// [`CameraPath::slow_orbit`].
    Orbit,
}

impl Named for PathKind {
    const WHAT: &'static str = "camera path";
    const NAMES: &'static [(&'static str, PathKind)] =
        &[("pan", PathKind::Pan), ("orbit", PathKind::Orbit)];
}

impl std::str::FromStr for PathKind {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        quadraster::name::parse(s)
    }
}

impl std::fmt::Display for PathKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name_of())
    }
}

/// World size of one pixel at the target's distance, for an image `height` pixels tall.
pub fn pixel_footprint(camera: &Camera, height: u32) -> f32 {
    let d = (camera.target - camera.eye).length();
    2.0 * d * (camera.fov_y_degrees.to_radians() * 0.5).tan() / height as f32
}

/// The camera's right and (true, perpendicular) up unit vectors.
pub fn camera_axes(camera: &Camera) -> (Vec3, Vec3) {
    let forward = (camera.target - camera.eye).normalize();
    let right = forward.cross(camera.up).normalize();
    (right, right.cross(forward))
}

/// A camera animation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraPath {
    /// Translate eye and target together so that the image of the plane at the
    /// target's depth moves by `pixels_per_frame` (x right, y down) every frame.
    /// The camera itself moves the other way: `-px * footprint * right +
    /// py * footprint * up`.
    Pan {
        start: Camera,
        /// The image height the footprint is measured for.
        height: u32,
        pixels_per_frame: Vec2,
    },
    /// Turn the eye around the target, about the camera's `up`, by `degrees_per_frame`
    /// (positive: counter-clockwise seen from above). The target stays at the image
    /// centre; a point `r` nearer or farther than the target, on the view axis, moves
    /// across by about `r * cos(elevation) * radians / footprint` pixels a frame
    /// (points beside the target in its own plane move much less: they mostly change
    /// depth).
    Orbit {
        start: Camera,
        degrees_per_frame: f32,
    },
}

impl CameraPath {
    /// The slow path of `kind` from `start`, for an image `height` pixels tall.
    pub fn slow(kind: PathKind, start: Camera, height: u32) -> CameraPath {
        match kind {
            PathKind::Pan => CameraPath::slow_pan(start, height),
            PathKind::Orbit => CameraPath::slow_orbit(start, height),
        }
    }

    /// A slow sub-pixel pan: a quarter pixel a frame to the right and an eighth down.
    pub fn slow_pan(start: Camera, height: u32) -> CameraPath {
        CameraPath::Pan {
            start,
            height,
            pixels_per_frame: Vec2::new(0.25, 0.125),
        }
    }

    /// A slow orbit: `r * radians / footprint = 0.25` for `r` the half-height of the
    /// view at the target's distance, i.e. a point that far in front of or behind the
    /// target moves about a quarter pixel a frame (less the elevation's cosine).
    pub fn slow_orbit(start: Camera, height: u32) -> CameraPath {
        let fp = pixel_footprint(&start, height);
        let r = fp * height as f32 * 0.5;
        CameraPath::Orbit {
            start,
            degrees_per_frame: (0.25 * fp / r).to_degrees(),
        }
    }

    /// The camera of frame `t`.
    pub fn at(&self, t: u32) -> Camera {
        match *self {
            CameraPath::Pan {
                start,
                height,
                pixels_per_frame,
            } => {
                let fp = pixel_footprint(&start, height);
                let (right, up) = camera_axes(&start);
                let shift = (-pixels_per_frame.x * right + pixels_per_frame.y * up) * fp * t as f32;
                Camera {
                    eye: start.eye + shift,
                    target: start.target + shift,
                    ..start
                }
            }
            CameraPath::Orbit {
                start,
                degrees_per_frame,
            } => {
                let axis = start.up.normalize();
                let q = Quat::from_axis_angle(axis, (degrees_per_frame * t as f32).to_radians());
                Camera {
                    eye: start.target + q * (start.eye - start.target),
                    ..start
                }
            }
        }
    }

    /// Frames `0..n`.
    pub fn frames(&self, n: u32) -> Vec<Camera> {
        (0..n).map(|t| self.at(t)).collect()
    }
}

/// Where a world point lands in a `width` x `height` image (framebuffer pixels, x
/// right, y down, pixel centres at +0.5), or `None` behind the eye.
pub fn project(camera: &Camera, width: u32, height: u32, p: Vec3) -> Option<Vec2> {
    let clip = camera.view_proj(width as f32 / height as f32) * p.extend(1.0);
    if clip.w <= 0.0 {
        return None;
    }
    let ndc = clip.truncate() / clip.w;
    Some(Vec2::new(
        (ndc.x * 0.5 + 0.5) * width as f32,
        (0.5 - ndc.y * 0.5) * height as f32,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            eye: Vec3::new(0.3, 2.0, 5.0),
            target: Vec3::new(0.0, 0.5, 0.0),
            up: Vec3::Y,
            fov_y_degrees: 40.0,
            near: 0.1,
            far: 100.0,
        }
    }

    #[test]
    fn pan_moves_points_at_target_depth_by_the_stated_pixels() {
        let (w, h) = (64, 48);
        let cam = camera();
        let v = Vec2::new(0.25, 0.125);
        let path = CameraPath::Pan {
            start: cam,
            height: h,
            pixels_per_frame: v,
        };
        let (right, up) = camera_axes(&cam);
        // Points in the plane through the target, perpendicular to the view.
        let fp = pixel_footprint(&cam, h);
        for p in [
            cam.target,
            cam.target + right * 10.0 * fp,
            cam.target - up * 7.0 * fp + right * 3.0 * fp,
        ] {
            let p0 = project(&cam, w, h, p).unwrap();
            for (t, c) in path.frames(9).iter().enumerate() {
                let pt = project(c, w, h, p).unwrap();
                let moved = pt - p0;
                let want = v * t as f32;
                assert!(
                    (moved - want).length() < 2e-3,
                    "frame {t}: moved {moved}, want {want}"
                );
            }
        }
        assert_eq!(path.at(0), cam);
        // The view direction does not change.
        let d0 = (cam.target - cam.eye).normalize();
        let d8 = path.at(8).target - path.at(8).eye;
        assert!((d8.normalize() - d0).length() < 1e-6);
    }

    #[test]
    fn orbit_keeps_target_and_distance_and_moves_slowly() {
        let (w, h) = (64, 48);
        let cam = camera();
        let path = CameraPath::slow_orbit(cam, h);
        let kind: PathKind = "orbit".parse().unwrap();
        assert_eq!(CameraPath::slow(kind, cam, h), path);
        for &(name, kind) in PathKind::NAMES {
            assert_eq!(name.parse::<PathKind>(), Ok(kind));
            assert_eq!(kind.to_string(), name);
        }
        assert!("spin".parse::<PathKind>().is_err());
        let d = (cam.eye - cam.target).length();
        for c in path.frames(6) {
            assert!(((c.eye - c.target).length() - d).abs() < 1e-4);
            let p = project(&c, w, h, c.target).unwrap();
            assert!((p - Vec2::new(32.0, 24.0)).length() < 1e-3);
        }
        // A point half the view's height behind the target moves about 0.25 px a frame.
        let fp = pixel_footprint(&cam, h);
        let behind = (cam.target - cam.eye).normalize();
        let q = cam.target + behind * fp * h as f32 * 0.5;
        let a = project(&path.at(0), w, h, q).unwrap();
        let b = project(&path.at(1), w, h, q).unwrap();
        let step = (b - a).length();
        assert!(step > 0.15 && step < 0.35, "orbit step {step} px");
    }
}

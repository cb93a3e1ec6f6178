//! Scene geometry: bounded planes (quads), boxes rotated about the vertical axis, and
//! spheres, each with a texture and, for independently moving objects, a velocity.
//! World coordinates follow the camera convention: x right, y down, z forward.

use nalgebra::Vector3;

use crate::texture::Texture;

/// The shape of an object.
#[derive(Debug, Clone)]
pub enum Shape {
    /// A rectangle: `origin` + s·`axis_u` + t·`axis_v`, s, t ∈ [0, 1].
    Quad {
        /// A corner.
        origin: Vector3<f64>,
        /// One edge from it.
        axis_u: Vector3<f64>,
        /// The other edge.
        axis_v: Vector3<f64>,
    },
    /// A box of half extents `half` centred at `centre`, rotated by `yaw_rad` about the y axis.
    Cuboid {
        /// Centre, metres.
        centre: Vector3<f64>,
        /// Half extents, metres.
        half: Vector3<f64>,
        /// Rotation about the vertical, radians.
        yaw_rad: f64,
    },
    /// A sphere.
    Sphere {
        /// Centre, metres.
        centre: Vector3<f64>,
        /// Radius, metres.
        radius: f64,
    },
}

/// A textured object, possibly moving.
#[derive(Debug, Clone)]
pub struct Object {
    /// Its shape at frame 0.
    pub shape: Shape,
    /// Its surface.
    pub texture: Texture,
    /// World displacement per frame (zero for the static scene).
    pub velocity: Vector3<f64>,
}

impl Object {
    /// Whether it moves.
    pub fn is_moving(&self) -> bool {
        self.velocity.norm() > 0.0
    }

    /// The shape moved to time `t`, in frames.
    fn at_time(&self, t: f64) -> Shape {
        let d = self.velocity * t;
        match &self.shape {
            Shape::Quad { origin, axis_u, axis_v } => Shape::Quad {
                origin: origin + d,
                axis_u: *axis_u,
                axis_v: *axis_v,
            },
            Shape::Cuboid { centre, half, yaw_rad } => Shape::Cuboid {
                centre: centre + d,
                half: *half,
                yaw_rad: *yaw_rad,
            },
            Shape::Sphere { centre, radius } => Shape::Sphere {
                centre: centre + d,
                radius: *radius,
            },
        }
    }
}

/// A ray hit: distance parameter along the ray and surface coordinates (metres) for texturing.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Distance along the ray (z = 1 units).
    pub t: f64,
    /// Surface coordinate u, metres.
    pub u: f64,
    /// Surface coordinate v, metres.
    pub v: f64,
    /// Index of the object hit.
    pub object: usize,
}

const EPS: f64 = 1e-9;

/// Intersection of `origin + t·dir` (t > 0) with `shape`, nearest first.
fn intersect(shape: &Shape, origin: &Vector3<f64>, dir: &Vector3<f64>) -> Option<(f64, f64, f64)> {
    match shape {
        Shape::Quad {
            origin: q,
            axis_u,
            axis_v,
        } => {
            let n = axis_u.cross(axis_v);
            let denom = n.dot(dir);
            if denom.abs() < EPS {
                return None;
            }
            let t = n.dot(&(q - origin)) / denom;
            if t <= EPS {
                return None;
            }
            let p = origin + dir * t - q;
            let (s, r) = (
                p.dot(axis_u) / axis_u.norm_squared(),
                p.dot(axis_v) / axis_v.norm_squared(),
            );
            ((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&r)).then(|| (t, s * axis_u.norm(), r * axis_v.norm()))
        }
        Shape::Sphere { centre, radius } => {
            let oc = origin - centre;
            let a = dir.norm_squared();
            let b = oc.dot(dir);
            let c = oc.norm_squared() - radius * radius;
            let disc = b * b - a * c;
            if disc < 0.0 {
                return None;
            }
            let sq = disc.sqrt();
            let t = if (-b - sq) / a > EPS {
                (-b - sq) / a
            } else {
                (-b + sq) / a
            };
            if t <= EPS {
                return None;
            }
            let p = (origin + dir * t - centre) / *radius;
            let u = p.z.atan2(p.x) * radius;
            let v = p.y.clamp(-1.0, 1.0).acos() * radius;
            Some((t, u, v))
        }
        Shape::Cuboid { centre, half, yaw_rad } => {
            // Into the box frame: undo the yaw about y.
            let (s, c) = yaw_rad.sin_cos();
            let to_local = |v: &Vector3<f64>| Vector3::new(c * v.x - s * v.z, v.y, s * v.x + c * v.z);
            let o = to_local(&(origin - centre));
            let d = to_local(dir);
            let (mut t_near, mut t_far) = (f64::NEG_INFINITY, f64::INFINITY);
            let mut axis = 0;
            for i in 0..3 {
                if d[i].abs() < EPS {
                    if o[i].abs() > half[i] {
                        return None;
                    }
                    continue;
                }
                let (mut t0, mut t1) = ((-half[i] - o[i]) / d[i], (half[i] - o[i]) / d[i]);
                if t0 > t1 {
                    std::mem::swap(&mut t0, &mut t1);
                }
                if t0 > t_near {
                    t_near = t0;
                    axis = i;
                }
                t_far = t_far.min(t1);
            }
            if t_near > t_far || t_near <= EPS {
                return None;
            }
            let p = o + d * t_near;
            let (u, v) = match axis {
                0 => (p.z + half.z, p.y + half.y),
                1 => (p.x + half.x, p.z + half.z),
                _ => (p.x + half.x, p.y + half.y),
            };
            Some((t_near, u + 10.0 * axis as f64, v))
        }
    }
}

/// The objects of one frame (moving ones displaced), ready for ray casting.
pub struct FrameScene<'a> {
    objects: &'a [Object],
    shapes: Vec<Shape>,
}

impl<'a> FrameScene<'a> {
    /// The scene at time `t_frames` (moving objects moved; fractional under a rolling shutter).
    pub fn new(objects: &'a [Object], t_frames: f64) -> Self {
        Self {
            objects,
            shapes: objects.iter().map(|o| o.at_time(t_frames)).collect(),
        }
    }

    /// Nearest hit of the ray.
    pub fn cast(&self, origin: &Vector3<f64>, dir: &Vector3<f64>) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        for (object, shape) in self.shapes.iter().enumerate() {
            if let Some((t, u, v)) = intersect(shape, origin, dir) {
                if best.is_none_or(|b| t < b.t) {
                    best = Some(Hit { t, u, v, object });
                }
            }
        }
        best
    }

    /// Object `i`.
    pub fn object(&self, i: usize) -> &Object {
        &self.objects[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::Texture;

    fn obj(shape: Shape) -> Object {
        Object {
            shape,
            texture: Texture::Checker {
                period: 1.0,
                a: [0.0; 3],
                b: [1.0; 3],
            },
            velocity: Vector3::zeros(),
        }
    }

    #[test]
    fn rays_hit_the_nearest_surface_at_the_right_distance() {
        let objects = vec![
            obj(Shape::Quad {
                origin: Vector3::new(-5.0, -5.0, 10.0),
                axis_u: Vector3::new(10.0, 0.0, 0.0),
                axis_v: Vector3::new(0.0, 10.0, 0.0),
            }),
            obj(Shape::Sphere {
                centre: Vector3::new(0.0, 0.0, 5.0),
                radius: 1.0,
            }),
            obj(Shape::Cuboid {
                centre: Vector3::new(3.0, 0.0, 6.0),
                half: Vector3::new(0.5, 0.5, 0.5),
                yaw_rad: 0.3,
            }),
        ];
        let scene = FrameScene::new(&objects, 0.0);
        let o = Vector3::zeros();
        let h = scene.cast(&o, &Vector3::new(0.0, 0.0, 1.0)).expect("sphere");
        assert_eq!(h.object, 1);
        assert!((h.t - 4.0).abs() < 1e-12);
        let h = scene.cast(&o, &Vector3::new(0.2, 0.2, 1.0)).expect("wall");
        assert_eq!(h.object, 0);
        assert!((h.t - 10.0).abs() < 1e-12, "t is the depth when dir.z = 1");
        let h = scene.cast(&o, &Vector3::new(0.5, 0.0, 1.0)).expect("box");
        assert_eq!(h.object, 2);
        assert!(h.t > 5.0 && h.t < 6.5);
        assert!(scene.cast(&o, &Vector3::new(0.0, 0.0, -1.0)).is_none());
    }
}

//! Surface textures: procedural value noise (fBm), photographs, checkerboards and
//! stripes (repetitive), and near-flat surfaces (low texture). Sampled at surface
//! coordinates (u, v) in metres, so texture scale is physical and stays put when the
//! camera moves.

use std::sync::Arc;

/// An RGB photograph in linear [0, 1] floats, sampled with wrap-around.
#[derive(Debug, Clone)]
pub struct Photo {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Linear RGB, row-major.
    pub rgb: Vec<[f32; 3]>,
}

impl Photo {
    fn sample(&self, u: f64, v: f64) -> [f32; 3] {
        let x = u.rem_euclid(self.width as f64);
        let y = v.rem_euclid(self.height as f64);
        let (x0, y0) = (x.floor() as usize % self.width, y.floor() as usize % self.height);
        let (x1, y1) = ((x0 + 1) % self.width, (y0 + 1) % self.height);
        let (fx, fy) = ((x - x.floor()) as f32, (y - y.floor()) as f32);
        let p = |x: usize, y: usize| self.rgb[y * self.width + x];
        let mix = |a: [f32; 3], b: [f32; 3], t: f32| {
            [
                a[0] + (b[0] - a[0]) * t,
                a[1] + (b[1] - a[1]) * t,
                a[2] + (b[2] - a[2]) * t,
            ]
        };
        mix(mix(p(x0, y0), p(x1, y0), fx), mix(p(x0, y1), p(x1, y1), fx), fy)
    }
}

/// How a surface is coloured.
#[derive(Debug, Clone)]
pub enum Texture {
    /// fBm value noise: `frequency` cycles per metre, `octaves`, two colours blended.
    Noise {
        /// Seed of the noise.
        seed: u32,
        /// Cycles per metre.
        frequency: f64,
        /// Octaves.
        octaves: u32,
        /// Colour at low noise values.
        dark: [f32; 3],
        /// Colour at high noise values.
        light: [f32; 3],
    },
    /// A photograph, `pixels_per_metre` on the surface, shifted by `offset` pixels.
    Photo {
        /// The photograph.
        photo: Arc<Photo>,
        /// Its pixels per metre on the surface.
        pixels_per_metre: f64,
        /// Shift, pixels.
        offset: [f64; 2],
    },
    /// Checkerboard of `period` metres: a repetitive texture.
    Checker {
        /// Side of a square, metres.
        period: f64,
        /// Colour of the even squares (linear RGB, 0–1).
        a: [f32; 3],
        /// Colour of the odd squares.
        b: [f32; 3],
    },
    /// Stripes along u of `period` metres: repetitive along one direction, featureless along the other.
    Stripes {
        /// Width of a stripe pair, metres.
        period: f64,
        /// Colour of the first stripe (linear RGB, 0–1).
        a: [f32; 3],
        /// Colour of the second stripe.
        b: [f32; 3],
    },
    /// Almost uniform: a colour with faint noise of amplitude `amplitude`.
    LowTexture {
        /// Seed of the noise.
        seed: u32,
        /// The colour.
        colour: [f32; 3],
        /// Amplitude of the noise.
        amplitude: f32,
    },
}

fn hash(seed: u32, x: i64, y: i64) -> f32 {
    let mut h = (x as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (y as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f)
        ^ u64::from(seed);
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    (h >> 40) as f32 / (1u64 << 24) as f32
}

fn value_noise(seed: u32, u: f64, v: f64) -> f32 {
    let (x0, y0) = (u.floor(), v.floor());
    let (fx, fy) = ((u - x0) as f32, (v - y0) as f32);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let (xi, yi) = (x0 as i64, y0 as i64);
    let a = hash(seed, xi, yi) + (hash(seed, xi + 1, yi) - hash(seed, xi, yi)) * sx;
    let b = hash(seed, xi, yi + 1) + (hash(seed, xi + 1, yi + 1) - hash(seed, xi, yi + 1)) * sx;
    a + (b - a) * sy
}

fn blend(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

impl Texture {
    /// Colour at surface coordinates (u, v), metres.
    pub fn sample(&self, u: f64, v: f64) -> [f32; 3] {
        match self {
            Texture::Noise {
                seed,
                frequency,
                octaves,
                dark,
                light,
            } => {
                let (mut amp, mut freq, mut sum, mut norm) = (1.0f32, *frequency, 0.0f32, 0.0f32);
                for o in 0..*octaves {
                    sum += amp * value_noise(seed.wrapping_add(o * 7919), u * freq, v * freq);
                    norm += amp;
                    amp *= 0.5;
                    freq *= 2.03;
                }
                blend(*dark, *light, sum / norm)
            }
            Texture::Photo {
                photo,
                pixels_per_metre,
                offset,
            } => photo.sample(u * pixels_per_metre + offset[0], v * pixels_per_metre + offset[1]),
            Texture::Checker { period, a, b } => {
                let parity = ((u / period).floor() as i64 + (v / period).floor() as i64).rem_euclid(2);
                if parity == 0 {
                    *a
                } else {
                    *b
                }
            }
            Texture::Stripes { period, a, b } => {
                if (u / period).floor() as i64 % 2 == 0 {
                    *a
                } else {
                    *b
                }
            }
            Texture::LowTexture {
                seed,
                colour,
                amplitude,
            } => {
                let n = value_noise(*seed, u * 2.0, v * 2.0) - 0.5;
                colour.map(|c| c + amplitude * n)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn textures_are_deterministic_and_in_range() {
        let t = Texture::Noise {
            seed: 3,
            frequency: 4.0,
            octaves: 3,
            dark: [0.1; 3],
            light: [0.9; 3],
        };
        for k in 0..100 {
            let (u, v) = (k as f64 * 0.137, k as f64 * -0.071);
            let c = t.sample(u, v);
            assert_eq!(c, t.sample(u, v));
            assert!(c.iter().all(|x| (0.0..=1.0).contains(x)));
        }
        let checker = Texture::Checker {
            period: 1.0,
            a: [0.0; 3],
            b: [1.0; 3],
        };
        assert_ne!(checker.sample(0.5, 0.5), checker.sample(1.5, 0.5));
        assert_eq!(checker.sample(0.5, 0.5), checker.sample(1.5, 1.5));
    }
}

//! Rounding that vectorises: `f32::round` is a call to libm's `roundf` per value on the
//! baseline x86-64 target (no SSE4.1), which keeps a loop around it scalar. Used where
//! per-pixel or per-value rounding showed in profiles (descriptor quantisation, 8-bit copies
//! for OpenCV: ~1 % of mining together).

/// `x.round()` (halves away from zero) for |x| < 2³¹, to the bit, sign of zero included
/// (NaN gives ±0, where `round` keeps it).
pub(crate) fn round_half_away(x: f32) -> f32 {
    // Truncation through i32 is exact below 2³¹; the sign keeps −0.4 at −0.0 as `round` does.
    let t = ((x as i32) as f32).copysign(x);
    // The fraction x − t is exact (both share x's binade or t is 0).
    let f = x - t;
    if f >= 0.5 {
        t + 1.0
    } else if f <= -0.5 {
        t - 1.0
    } else {
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same bits as `f32::round` over every f32 in ±4096 one in 61 (all binades, halves and
    /// their neighbours included) and at the edges.
    #[test]
    fn round_half_away_is_f32_round() {
        let check = |x: f32| assert_eq!(round_half_away(x).to_bits(), x.round().to_bits(), "{x:e}");
        let top = 4096f32.to_bits();
        for bits in (0..=top).step_by(61) {
            check(f32::from_bits(bits));
            check(-f32::from_bits(bits));
        }
        for k in 0..=8192 {
            let half = k as f32 * 0.5;
            for x in [
                half,
                half.next_up(),
                half.next_down(),
                -half,
                (-half).next_up(),
                (-half).next_down(),
            ] {
                check(x);
            }
        }
        for x in [
            0.0,
            -0.0,
            0.49999997,
            -0.49999997,
            8388607.5,
            8388608.0,
            -8388609.0,
            2e9,
            -2e9,
        ] {
            check(x);
        }
    }
}

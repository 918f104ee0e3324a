//! Standard normal draws by the ziggurat method (Marsaglia and Tsang, "The
//! Ziggurat Method for Generating Random Variables", 2000).
//!
//! A random-matrix sample-step draws about thirty normals and a parametric
//! one twenty, so this is the innermost loop of every study. The density is
//! covered by 256 layers of equal area; a draw picks a layer and a point in
//! it from one 64-bit word, and is accepted at once unless the point falls
//! in the sliver of its layer that sticks out of the density (about 1 % of
//! draws), which then takes an exact test, or in the tail beyond the base
//! layer, which is sampled exactly. The result is an exact standard normal.

use std::sync::OnceLock;

use rand::Rng;

use crate::lanes::LANES;
use crate::rng::Streams;

/// Layers of the ziggurat.
const LAYERS: usize = 256;
/// Where the tail starts, and the area of each layer, for 256 layers of
/// `exp(-x²/2)` (the values that make the top layer end exactly at 0).
const TAIL: f64 = 3.654_152_885_361_009;
const AREA: f64 = 0.004_928_673_233_99;

/// The layer boundaries `x[i]` (decreasing, `x[256] = 0`; `x[0]` is the
/// width of a rectangle with the area of the base layer and its tail) and
/// the density at each, `f[i] = exp(-x[i]²/2)`.
struct Ziggurat {
    x: [f64; LAYERS + 1],
    f: [f64; LAYERS + 1],
}

fn density(x: f64) -> f64 {
    (-0.5 * x * x).exp()
}

fn ziggurat() -> &'static Ziggurat {
    static TABLES: OnceLock<Ziggurat> = OnceLock::new();
    TABLES.get_or_init(|| {
        let mut x = [0.0; LAYERS + 1];
        x[0] = AREA / density(TAIL);
        x[1] = TAIL;
        for i in 1..LAYERS - 1 {
            // Layer i spans heights f(x[i]) .. f(x[i+1]) with area AREA.
            x[i + 1] = (-2.0 * (AREA / x[i] + density(x[i])).ln()).sqrt();
        }
        x[LAYERS] = 0.0;
        Ziggurat { x, f: x.map(density) }
    })
}

/// Uniform on [0, 1) from the top 52 bits of a word.
#[inline(always)]
fn unit_52(word: u64) -> f64 {
    (word >> 12) as f64 * (1.0 / (1u64 << 52) as f64)
}

/// Uniform on the open interval (0, 1), from the top 53 bits of one word.
#[inline(always)]
pub fn open_unit<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    open_unit_of(rng.next_u64())
}

/// [`open_unit`] of a given word.
#[inline(always)]
pub fn open_unit_of(word: u64) -> f64 {
    ((word >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
}

/// One standard normal draw.
#[inline(always)]
pub fn normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    Normal::new().draw(rng)
}

/// The standard normal sampler, holding its tables: code that draws many
/// normals in a row looks them up once instead of at every draw.
#[derive(Clone, Copy)]
pub struct Normal(&'static Ziggurat);

impl Default for Normal {
    fn default() -> Normal {
        Normal::new()
    }
}

impl Normal {
    #[inline(always)]
    pub fn new() -> Normal {
        Normal(ziggurat())
    }

    /// One standard normal draw, the same as [`normal`].
    #[inline(always)]
    pub fn draw<R: Rng + ?Sized>(self, rng: &mut R) -> f64 {
        loop {
            let core = self.core(rng.next_u64());
            if core.inside {
                return core.value;
            }
            if let Some(x) = beyond_the_core(rng, self.0, core.layer, core.x) {
                return core.sign * x;
            }
        }
    }

    /// One draw in every lane of `streams`: lane `l` gets the draw that
    /// [`Normal::draw`] makes from lane `l`'s stream. The lanes take their
    /// first word together; a lane whose point falls outside its layer's
    /// core goes on alone.
    #[inline(always)]
    pub fn draw_lanes(self, streams: &mut Streams) -> [f64; LANES] {
        let words = streams.words();
        let cores = words.map(|w| self.core(w));
        let mut out = cores.map(|c| c.value);
        if !cores.iter().all(|c| c.inside) {
            self.finish_lanes(streams, &cores, &mut out);
        }
        out
    }

    /// The lanes of [`Normal::draw_lanes`] whose first word did not land in a core.
    #[cold]
    fn finish_lanes(self, streams: &mut Streams, cores: &[Core; LANES], out: &mut [f64; LANES]) {
        for (l, core) in cores.iter().enumerate().filter(|(_, c)| !c.inside) {
            let mut lane = streams.lane(l);
            out[l] = match beyond_the_core(&mut lane, self.0, core.layer, core.x) {
                Some(x) => core.sign * x,
                None => self.draw(&mut lane),
            };
        }
    }

    /// What one word gives: bits 0-7 pick the layer, bit 8 the sign, bits
    /// 12-63 the point; inside the layer's core, the point is the draw.
    #[inline(always)]
    fn core(self, word: u64) -> Core {
        let z = self.0;
        let layer = (word & 0xff) as usize;
        let sign = if word & 0x100 == 0 { 1.0 } else { -1.0 };
        let x = unit_52(word) * z.x[layer];
        Core { layer, sign, x, inside: x < z.x[layer + 1], value: sign * x }
    }
}

/// One word's point in the ziggurat.
#[derive(Clone, Copy)]
struct Core {
    layer: usize,
    sign: f64,
    x: f64,
    inside: bool,
    value: f64,
}

/// The rare draws outside a layer's core: the base layer's tail, or the
/// test of a point in a layer's sliver against the density. `None` rejects.
#[cold]
fn beyond_the_core<R: Rng + ?Sized>(rng: &mut R, z: &Ziggurat, i: usize, x: f64) -> Option<f64> {
    if i == 0 {
        // The tail beyond TAIL, exactly (Marsaglia 1964).
        loop {
            let a = -open_unit(rng).ln() / TAIL;
            let b = -open_unit(rng).ln();
            if 2.0 * b > a * a {
                return Some(TAIL + a);
            }
        }
    }
    let height = z.f[i] + open_unit(rng) * (z.f[i + 1] - z.f[i]);
    (height < density(x)).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layers_close_at_the_top_with_equal_areas() {
        let z = ziggurat();
        // The recurrence ends at x[255] where the top layer, from f(x[255]) to
        // f(0) = 1, must have the same area: x[255] (1 - f(x[255])) = AREA.
        let top = z.x[LAYERS - 1] * (1.0 - z.f[LAYERS - 1]);
        assert!((top - AREA).abs() < 1e-9 * AREA.max(1.0), "top layer area {top} vs {AREA}");
        assert!(z.x.windows(2).all(|w| w[0] > w[1]), "boundaries decrease");
        for i in 1..LAYERS - 1 {
            let area = z.x[i] * (z.f[i + 1] - z.f[i]);
            assert!((area - AREA).abs() < 1e-12, "layer {i}: {area}");
        }
    }
}

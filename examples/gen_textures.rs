//! Generates the two textures the default scene uses, deterministically (fixed seeds, own PRNG):
//!
//! - `assets/textures/painted_diffuse.png`: 512×512 RGB, layered oil-paint brush strokes in a
//!   warm palette over a canvas ground (diffuse colour);
//! - `assets/textures/specular_mask.png`: 512×512 greyscale, white hand-drawn pen lines,
//!   hatching and doodles on black (where surfaces are shiny).
//!
//! Both tile seamlessly: every stroke and line is drawn on a torus and the noise lattices repeat
//! with the image. Run with `cargo run --example gen_textures [output-dir]`.

use std::f32::consts::{PI, TAU};
use std::path::{Path, PathBuf};

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

const SIZE: usize = 512;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args_os()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/textures"));
    std::fs::create_dir_all(&dir)?;

    let painting = paint();
    let rgb: Vec<u8> = painting.iter().flat_map(|c| c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)).collect();
    save(&dir.join("painted_diffuse.png"), &rgb, image::ExtendedColorType::Rgb8)?;

    let mask = draw_mask();
    let grey: Vec<u8> = mask.iter().map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8).collect();
    save(&dir.join("specular_mask.png"), &grey, image::ExtendedColorType::L8)?;
    Ok(())
}

fn save(path: &Path, pixels: &[u8], colour: image::ExtendedColorType) -> Result<(), Box<dyn std::error::Error>> {
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::Adaptive).write_image(
        pixels,
        SIZE as u32,
        SIZE as u32,
        colour,
    )?;
    std::fs::write(path, &bytes)?;
    println!("wrote {} ({} bytes)", path.display(), bytes.len());
    Ok(())
}

/// SplitMix64: tiny, fast, and good enough to scatter strokes.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn f(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }

    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f()
    }

    fn chance(&mut self, p: f32) -> bool {
        self.f() < p
    }
}

/// Lattice hash in [0, 1).
fn hash2(x: i32, y: i32, seed: u32) -> f32 {
    let mut h =
        (x as u32).wrapping_mul(0x8da6_b343) ^ (y as u32).wrapping_mul(0xd816_3841) ^ seed.wrapping_mul(0xcb1a_b31f);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297a_2d39);
    h ^= h >> 15;
    (h >> 8) as f32 / (1u32 << 24) as f32
}

fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    smooth(((x - a) / (b - a)).clamp(0.0, 1.0))
}

/// Value noise at texture position (u, v) ∈ [0, 1)², `period` cells across, repeating with the image.
fn value_noise(u: f32, v: f32, period: i32, seed: u32) -> f32 {
    let (x, y) = (u * period as f32, v * period as f32);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (smooth(x - x0), smooth(y - y0));
    let (ix, iy) = (x0 as i32, y0 as i32);
    let at = |dx: i32, dy: i32| hash2((ix + dx).rem_euclid(period), (iy + dy).rem_euclid(period), seed);
    let top = at(0, 0) + (at(1, 0) - at(0, 0)) * fx;
    let bottom = at(0, 1) + (at(1, 1) - at(0, 1)) * fx;
    top + (bottom - top) * fy
}

/// Fractal sum of value noise, normalised to about [0, 1].
fn fbm(u: f32, v: f32, period: i32, octaves: u32, seed: u32) -> f32 {
    let (mut sum, mut amp, mut norm, mut p) = (0.0, 1.0, 0.0, period);
    for o in 0..octaves {
        sum += amp * value_noise(u, v, p, seed.wrapping_add(o * 101));
        norm += amp;
        amp *= 0.5;
        p *= 2;
    }
    sum / norm
}

fn wrap(i: i32) -> usize {
    i.rem_euclid(SIZE as i32) as usize
}

fn mix3(a: [f32; 3], b: [f32; 3], t: f32) -> [f32; 3] {
    [0, 1, 2].map(|i| a[i] + (b[i] - a[i]) * t)
}

// ---------------------------------------------------------------------------------------------
// The painting.

/// The warm main palette (sRGB), dark to light, sampled along a smooth colour field.
const WARM: [[f32; 3]; 7] = [
    [0.42, 0.10, 0.12], // alizarin crimson
    [0.55, 0.22, 0.10], // burnt sienna
    [0.82, 0.33, 0.12], // cadmium red-orange
    [0.93, 0.55, 0.16], // cadmium orange
    [0.86, 0.67, 0.28], // yellow ochre
    [0.97, 0.84, 0.50], // Naples yellow
    [0.97, 0.92, 0.80], // warm white
];

/// Cool accents, used sparingly so the warm colours glow against them.
const ACCENTS: [[f32; 3]; 4] = [
    [0.13, 0.42, 0.44], // viridian-teal
    [0.27, 0.36, 0.58], // ultramarine grey
    [0.43, 0.48, 0.20], // olive
    [0.78, 0.40, 0.46], // rose madder
];

fn palette(t: f32) -> [f32; 3] {
    let x = t.clamp(0.0, 1.0) * (WARM.len() - 1) as f32;
    let i = (x.floor() as usize).min(WARM.len() - 2);
    mix3(WARM[i], WARM[i + 1], x - i as f32)
}

struct Stroke {
    x: f32,
    y: f32,
    angle: f32,
    len: f32,
    width: f32,
    /// Sideways bend at the ends, as a fraction of the length.
    curve: f32,
    colour: [f32; 3],
    opacity: f32,
    /// How quickly the brush runs dry towards the end of the stroke (0: never).
    dryness: f32,
}

fn paint() -> Vec<[f32; 3]> {
    let mut rng = Rng(0x5eed_0fa5_1100_2024);
    let mut canvas = vec![[0.0f32; 3]; SIZE * SIZE];

    // Ground: a warm primed canvas with a faint weave.
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (u, v) = (x as f32 / SIZE as f32, y as f32 / SIZE as f32);
            let tone = fbm(u, v, 4, 3, 7) - 0.5;
            let base = [0.86 + 0.08 * tone, 0.76 + 0.08 * tone, 0.60 + 0.06 * tone];
            canvas[y * SIZE + x] = base;
        }
    }

    // Coarse to fine: broad underpainting, body strokes, then small marks and highlights.
    let layers: [(usize, f32, f32, f32, f32, f32); 4] = [
        // count, width lo/hi, length/width ratio lo/hi, opacity
        (260, 34.0, 60.0, 2.2, 3.6, 0.55),
        (1400, 14.0, 26.0, 2.6, 4.6, 0.85),
        (2000, 7.0, 13.0, 2.8, 5.0, 0.9),
        (800, 3.5, 6.5, 3.0, 6.0, 0.95),
    ];
    for (layer, &(count, w_lo, w_hi, r_lo, r_hi, opacity)) in layers.iter().enumerate() {
        for _ in 0..count {
            let (x, y) = (rng.range(0.0, SIZE as f32), rng.range(0.0, SIZE as f32));
            let (u, v) = (x / SIZE as f32, y / SIZE as f32);
            // Flow field: a prevailing diagonal sweep bent into slow swirls.
            let swirl = fbm(u, v, 3, 3, 11) - 0.5;
            let angle = -0.6 + swirl * 2.6 * PI + rng.range(-0.18, 0.18);
            // Colour field: broad regions of hue, plus a separate light/dark field.
            let hue = fbm(u, v, 3, 4, 23);
            let value = fbm(u, v, 4, 3, 37);
            let t = (hue - 0.5) * 2.2 + 0.5 + (value - 0.5) * 0.9 + rng.range(-0.12, 0.12);
            let mut colour = palette(t);
            if rng.chance(if layer == 0 { 0.12 } else { 0.05 }) {
                let accent = ACCENTS[(rng.next_u64() % ACCENTS.len() as u64) as usize];
                colour = mix3(accent, colour, rng.range(0.0, 0.35));
            }
            // Final layer: mostly highlights and a few dark accents for sparkle and depth.
            if layer == 3 {
                colour = if rng.chance(0.7) {
                    mix3(palette(t + 0.3), [1.0, 0.95, 0.82], rng.range(0.15, 0.45))
                } else {
                    colour.map(|c| c * rng.range(0.45, 0.7))
                };
            }
            let shade = 1.0 + rng.range(-0.08, 0.08);
            colour = colour.map(|c| c * shade);
            let width = rng.range(w_lo, w_hi);
            draw_stroke(
                &mut canvas,
                &Stroke {
                    x,
                    y,
                    angle,
                    len: width * rng.range(r_lo, r_hi),
                    width,
                    curve: rng.range(-0.18, 0.18),
                    colour,
                    opacity: opacity * rng.range(0.8, 1.0),
                    dryness: rng.range(0.2, 0.9),
                },
                &mut rng,
            );
        }
    }

    // The canvas weave shows through the paint a little, as on a real painting.
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (u, v) = (x as f32 / SIZE as f32, y as f32 / SIZE as f32);
            let weave = (TAU * x as f32 / 4.0).sin() * (TAU * y as f32 / 4.0).sin();
            let grain = value_noise(u, v, 256, 91) - 0.5;
            let k = 1.0 + 0.025 * weave + 0.03 * grain;
            let p = &mut canvas[y * SIZE + x];
            *p = p.map(|c| c * k);
        }
    }
    canvas
}

/// One brush stroke: a bent, tapered band whose bristles leave parallel streaks, running dry
/// towards its end, lit as a slight ridge of paint. Drawn on the torus so the image tiles.
fn draw_stroke(canvas: &mut [[f32; 3]], s: &Stroke, rng: &mut Rng) {
    let bristle_count = (s.width * 1.3).clamp(6.0, 48.0) as usize;
    // Per bristle: how much paint it carries, and a small brightness offset.
    let load: Vec<f32> = (0..bristle_count).map(|_| rng.range(0.0, 1.0)).collect();
    let tint: Vec<f32> = (0..bristle_count).map(|_| rng.range(-0.07, 0.07)).collect();
    let (sin, cos) = s.angle.sin_cos();
    let half_len = s.len * 0.5;
    let half_w = s.width * 0.5;
    let reach = (half_len + s.width * (1.0 + s.curve.abs() * 2.0)).ceil() as i32;
    let seed = rng.next_u64() as u32;
    let (cx, cy) = (s.x.floor() as i32, s.y.floor() as i32);
    for py in cy - reach..=cy + reach {
        for px in cx - reach..=cx + reach {
            let dx = px as f32 + 0.5 - s.x;
            let dy = py as f32 + 0.5 - s.y;
            let along = dx * cos + dy * sin;
            let sn = along / half_len;
            if sn.abs() > 1.05 {
                continue;
            }
            let across = -dx * sin + dy * cos - s.curve * s.len * sn * sn;
            // Rounded, slightly tapered ends; the brush is widest a little after touching down.
            let profile = (1.0 - sn.abs().powf(3.0)).max(0.0).powf(0.35) * (1.0 - 0.15 * sn);
            let hw = half_w * profile;
            if hw <= 0.0 {
                continue;
            }
            let edge = smoothstep(-0.9, 0.9, hw - across.abs());
            if edge <= 0.0 {
                continue;
            }
            // Which bristle paints this point, blended smoothly between neighbours.
            let q = ((across / hw + 1.0) * 0.5).clamp(0.0, 0.999) * bristle_count as f32;
            let bi = (q.floor() as usize).min(bristle_count - 1);
            let bj = (bi + 1).min(bristle_count - 1);
            let f = smooth(q - q.floor());
            let bristle_load = load[bi] + (load[bj] - load[bi]) * f;
            let bristle_tint = tint[bi] + (tint[bj] - tint[bi]) * f;
            // Paint left on the brush at this point along the stroke; streaky noise breaks it up.
            let progress = (sn + 1.0) * 0.5;
            let remaining = 1.0 - s.dryness * smoothstep(0.25, 1.0, progress);
            let streak = value_noise(progress * 0.5, (bi as f32 + 0.5) / bristle_count as f32, 8, seed);
            let deposit = smoothstep(-0.12, 0.12, remaining - bristle_load * 0.8 - streak * 0.35 + 0.15);
            let alpha = s.opacity * edge * deposit;
            if alpha <= 0.0 {
                continue;
            }
            // A ridge of paint lit from the upper left: one side of the stroke a touch lighter.
            let light = -(across / hw) * (sin * 0.7 + cos * 0.7).signum() * 0.05;
            let k = 1.0 + bristle_tint + light;
            let p = &mut canvas[wrap(py) * SIZE + wrap(px)];
            for (pc, sc) in p.iter_mut().zip(s.colour) {
                *pc += (sc * k - *pc) * alpha;
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The specular mask.

/// A pen: draws antialiased lines of varying pressure onto a greyscale sheet, keeping the
/// brightest ink where lines cross.
struct Sheet {
    ink: Vec<f32>,
}

impl Sheet {
    fn dot(&mut self, x: f32, y: f32, radius: f32, intensity: f32) {
        let r = radius.ceil() as i32 + 1;
        let (cx, cy) = (x.floor() as i32, y.floor() as i32);
        for py in cy - r..=cy + r {
            for px in cx - r..=cx + r {
                let d = ((px as f32 + 0.5 - x).powi(2) + (py as f32 + 0.5 - y).powi(2)).sqrt();
                let cover = (radius + 0.5 - d).clamp(0.0, 1.0) * intensity;
                let p = &mut self.ink[wrap(py) * SIZE + wrap(px)];
                *p = p.max(cover);
            }
        }
    }

    /// Stroke a path, sampled densely enough that overlapping discs form a smooth line.
    /// Pressure wavers along the line; the width follows it.
    fn line(&mut self, points: &[(f32, f32)], width: f32, intensity: f32, rng: &mut Rng) {
        let phase = rng.range(0.0, TAU);
        let mut travelled = 0.0f32;
        for pair in points.windows(2) {
            let ((x0, y0), (x1, y1)) = (pair[0], pair[1]);
            let len = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
            let steps = (len / 0.5).ceil().max(1.0) as usize;
            for i in 0..steps {
                let t = i as f32 / steps as f32;
                let d = travelled + len * t;
                let pressure = 0.82 + 0.18 * (d * 0.045 + phase).sin() * (d * 0.013).cos();
                self.dot(
                    x0 + (x1 - x0) * t,
                    y0 + (y1 - y0) * t,
                    width * 0.5 * (0.75 + 0.25 * pressure),
                    intensity * pressure,
                );
            }
            travelled += len;
        }
    }
}

/// Offsets points sideways by a slow, smooth wobble, as a hand does.
fn wobble(points: Vec<(f32, f32)>, amplitude: f32, rng: &mut Rng) -> Vec<(f32, f32)> {
    let (f1, f2) = (rng.range(0.02, 0.05), rng.range(0.07, 0.13));
    let (p1, p2) = (rng.range(0.0, TAU), rng.range(0.0, TAU));
    let mut out = Vec::with_capacity(points.len());
    let mut d = 0.0;
    for i in 0..points.len() {
        let (x, y) = points[i];
        let (ax, ay) = points[i.saturating_sub(1)];
        let (bx, by) = points[(i + 1).min(points.len() - 1)];
        let (tx, ty) = (bx - ax, by - ay);
        let tl = (tx * tx + ty * ty).sqrt().max(1e-6);
        if i > 0 {
            d += ((x - ax).powi(2) + (y - ay).powi(2)).sqrt();
        }
        let off = amplitude * (0.7 * (d * f1 + p1).sin() + 0.3 * (d * f2 + p2).sin());
        out.push((x - ty / tl * off, y + tx / tl * off));
    }
    out
}

/// A straight stroke from a to b as a dense polyline (so it can wobble).
fn segment(a: (f32, f32), b: (f32, f32)) -> Vec<(f32, f32)> {
    let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
    let n = (len / 3.0).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| {
            let t = i as f32 / n as f32;
            (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t)
        })
        .collect()
}

fn draw_mask() -> Vec<f32> {
    let mut rng = Rng(0x0d00_d1e5_u64);
    let mut sheet = Sheet { ink: vec![0.0; SIZE * SIZE] };
    let pen = |rng: &mut Rng| rng.range(2.2, 3.6);

    // Hatched patches: bundles of parallel wobbly strokes, some cross-hatched.
    for _ in 0..18 {
        let (cx, cy) = (rng.range(0.0, 512.0), rng.range(0.0, 512.0));
        let angle = rng.range(0.0, PI);
        let count = 5 + (rng.next_u64() % 8) as usize;
        let spacing = rng.range(5.0, 8.5);
        let length = rng.range(36.0, 80.0);
        let passes = if rng.chance(0.35) { 2 } else { 1 };
        let intensity = rng.range(0.7, 1.0);
        for pass in 0..passes {
            let a = angle + pass as f32 * rng.range(1.1, 1.6);
            let (s, c) = a.sin_cos();
            for i in 0..count {
                let off = (i as f32 - count as f32 * 0.5) * spacing + rng.range(-1.0, 1.0);
                let l = length * rng.range(0.75, 1.1);
                let shift = rng.range(-5.0, 5.0);
                let (mx, my) = (cx - s * off + c * shift, cy + c * off + s * shift);
                let pts = segment((mx - c * l * 0.5, my - s * l * 0.5), (mx + c * l * 0.5, my + s * l * 0.5));
                let pts = wobble(pts, rng.range(0.6, 1.6), &mut rng);
                let w = pen(&mut rng) * 0.85;
                sheet.line(&pts, w, intensity, &mut rng);
            }
        }
    }

    // Spirals.
    for _ in 0..5 {
        let (cx, cy) = (rng.range(0.0, 512.0), rng.range(0.0, 512.0));
        let turns = rng.range(2.0, 3.5);
        let r_max = rng.range(18.0, 36.0);
        let spin = if rng.chance(0.5) { 1.0 } else { -1.0 };
        let start = rng.range(0.0, TAU);
        let n = (turns * 80.0) as usize;
        let pts: Vec<_> = (0..=n)
            .map(|i| {
                let t = i as f32 / n as f32;
                let a = start + spin * t * turns * TAU;
                let r = 2.0 + r_max * t;
                (cx + r * a.cos(), cy + r * a.sin())
            })
            .collect();
        let pts = wobble(pts, 1.2, &mut rng);
        let w = pen(&mut rng);
        sheet.line(&pts, w, rng.range(0.85, 1.0), &mut rng);
    }

    // Loose circles and ellipses, traced a little more than once like a quick sketch.
    for _ in 0..11 {
        let (cx, cy) = (rng.range(0.0, 512.0), rng.range(0.0, 512.0));
        let (rx, ry) = (rng.range(10.0, 34.0), rng.range(10.0, 34.0));
        let tilt = rng.range(0.0, PI);
        let sweep = rng.range(1.05, 1.4) * TAU;
        let start = rng.range(0.0, TAU);
        let n = 160;
        let pts: Vec<_> = (0..=n)
            .map(|i| {
                let t = i as f32 / n as f32;
                let a = start + t * sweep;
                // The radius drifts, so the overlap does not land on the start.
                let drift = 1.0 + 0.08 * t;
                let (ex, ey) = (rx * drift * a.cos(), ry * drift * a.sin());
                (cx + ex * tilt.cos() - ey * tilt.sin(), cy + ex * tilt.sin() + ey * tilt.cos())
            })
            .collect();
        let pts = wobble(pts, 1.0, &mut rng);
        let w = pen(&mut rng);
        sheet.line(&pts, w, rng.range(0.8, 1.0), &mut rng);
    }

    // Five-pointed stars drawn in one go.
    for _ in 0..5 {
        let (cx, cy) = (rng.range(0.0, 512.0), rng.range(0.0, 512.0));
        let r = rng.range(14.0, 26.0);
        let rot = rng.range(0.0, TAU);
        let corners: Vec<_> = (0..=5)
            .map(|i| {
                let a = rot + i as f32 * 2.0 * TAU / 5.0;
                (cx + r * a.cos(), cy + r * a.sin())
            })
            .collect();
        let mut pts = Vec::new();
        for pair in corners.windows(2) {
            pts.extend(segment(pair[0], pair[1]));
        }
        let pts = wobble(pts, 0.8, &mut rng);
        let w = pen(&mut rng);
        sheet.line(&pts, w, rng.range(0.85, 1.0), &mut rng);
    }

    // Long wavy lines and zigzags that run across the tile.
    for k in 0..9 {
        let (x0, y0) = (rng.range(0.0, 512.0), rng.range(0.0, 512.0));
        let angle = rng.range(0.0, TAU);
        let (s, c) = angle.sin_cos();
        let length = rng.range(140.0, 280.0);
        let zigzag = k % 3 == 2;
        let amp = rng.range(5.0, 12.0);
        let wavelength = rng.range(20.0, 40.0);
        let n = (length / 2.0) as usize;
        let pts: Vec<_> = (0..=n)
            .map(|i| {
                let d = i as f32 * 2.0;
                let phase = d / wavelength;
                let side = if zigzag {
                    amp * (4.0 * (phase - (phase + 0.5).floor()).abs() - 1.0)
                } else {
                    amp * (phase * TAU).sin()
                };
                (x0 + c * d - s * side, y0 + s * d + c * side)
            })
            .collect();
        let pts = wobble(pts, 1.5, &mut rng);
        let w = pen(&mut rng);
        sheet.line(&pts, w, rng.range(0.75, 1.0), &mut rng);
    }

    // Little crosses and dots scattered in the gaps.
    for _ in 0..40 {
        let (x, y) = (rng.range(0.0, 512.0), rng.range(0.0, 512.0));
        if rng.chance(0.5) {
            let r = rng.range(3.0, 6.0);
            let a = rng.range(0.0, PI);
            let (s, c) = a.sin_cos();
            for (dx, dy) in [(c, s), (-s, c)] {
                let pts = segment((x - dx * r, y - dy * r), (x + dx * r, y + dy * r));
                sheet.line(&pts, 2.2, 0.9, &mut rng);
            }
        } else {
            sheet.dot(x, y, rng.range(1.5, 2.8), rng.range(0.8, 1.0));
        }
    }

    // Dark paper with a faint tooth, so unlit areas are not perfectly uniform.
    let mut out = sheet.ink;
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (u, v) = (x as f32 / SIZE as f32, y as f32 / SIZE as f32);
            let paper = 0.05 + 0.035 * fbm(u, v, 8, 3, 5);
            let p = &mut out[y * SIZE + x];
            *p = paper + (1.0 - paper) * *p;
        }
    }
    out
}

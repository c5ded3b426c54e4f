//! Previews of results, drawn with plotters: a PNG filmstrip (one row of stick figures per
//! result) and an animated GIF (the results side by side, playing at their frame rate).
//! Both look from the side of the first frame's facing, so a walk goes left to right.
//! Text uses DejaVu Sans, embedded in the binary and registered with plotters' pure-Rust
//! `ab_glyph` backend: no system font is looked up at run time.

use anyhow::{anyhow, ensure, Context};
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use std::path::Path;
use std::sync::OnceLock;

/// The font family every drawing uses (registered on first use).
pub const FONT: &str = "sans-serif";

/// DejaVu Sans 2.37 (Bitstream Vera license, see `builder/assets/fonts/LICENSE`).
static DEJAVU_SANS: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// Registers the bundled font with plotters once; an error if the font does not parse.
pub fn register_fonts() -> anyhow::Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| register_font(FONT, FontStyle::Normal, DEJAVU_SANS).is_ok());
    ensure!(ok, "the bundled DejaVu Sans font does not parse");
    Ok(())
}

/// One result to draw: frames of joint positions (metres, Y up) and a caption.
pub struct Clip<'a> {
    /// `frames x joints` positions.
    pub frames: &'a [Vec<[f32; 3]>],
    /// Drawn beside the clip ("1: cost 0.36, 2 jumps").
    pub caption: String,
}

impl<'a> Clip<'a> {
    /// The `rank`-th result (from 0), captioned with its rank, cost and jumps where known.
    pub fn of_result(
        rank: usize,
        frames: &'a [Vec<[f32; 3]>],
        cost: Option<f32>,
        jumps: Option<u32>,
    ) -> Clip<'a> {
        let mut caption = format!("{}", rank + 1);
        if let Some(c) = cost {
            caption += &format!(": cost {c:.2}");
        }
        if let Some(j) = jumps {
            caption += &format!(", {}", crate::query::jumps_text(j));
        }
        Clip { frames, caption }
    }
}

const PALETTE: [RGBColor; 6] = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];

/// A side view: looks along the left-right axis of a clip's first frame, so that its
/// facing points right on screen.
#[derive(Clone, Copy)]
struct SideView {
    cos: f32,
    sin: f32,
}

impl SideView {
    fn of(first: &[[f32; 3]]) -> SideView {
        // Facing from the hips' left-right axis (canonical joints 1 = right hip, 4 = left).
        let yaw = match (first.get(1), first.get(4)) {
            (Some(a), Some(b)) => (b[2] - a[2]).atan2(b[0] - a[0]),
            _ => 0.0,
        };
        SideView {
            cos: yaw.cos(),
            sin: yaw.sin(),
        }
    }

    /// Horizontal screen coordinate of a world point, metres: along the facing.
    fn along(&self, p: &[f32; 3]) -> f32 {
        -self.sin * p[0] + self.cos * p[2]
    }
}

/// Draws one pose's bones: `at` maps a joint's (along-facing, height) in metres to pixels.
fn draw_pose<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    pose: &[[f32; 3]],
    parents: &[i32],
    view: SideView,
    at: impl Fn(f32, f32) -> (i32, i32),
    color: RGBColor,
) -> anyhow::Result<()> {
    for (q, p) in parents.iter().enumerate() {
        let Ok(p) = usize::try_from(*p) else { continue };
        let (Some(a), Some(b)) = (pose.get(q), pose.get(p)) else {
            continue;
        };
        let ends = vec![at(view.along(a), a[1]), at(view.along(b), b[1])];
        area.draw(&PathElement::new(ends, color.stroke_width(2)))
            .map_err(|e| anyhow!("{e}"))?;
    }
    Ok(())
}

/// Draws the clips as rows of `columns` stick figures seen from the side, from first frame
/// to last, every clip turned so its first frame faces right, its caption above the row;
/// writes the PNG at `path` atomically.
pub fn filmstrip(
    path: &Path,
    clips: &[Clip],
    parents: &[i32],
    columns: usize,
) -> anyhow::Result<()> {
    register_fonts()?;
    let rows = clips.len().max(1);
    let cell = 140u32;
    let (w, h) = (cell * columns as u32, cell * rows as u32);
    let mut pixels = vec![0u8; (w * h * 3) as usize];
    let root = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    for (r, clip) in clips.iter().enumerate() {
        let frames = clip.frames;
        let Some(first) = frames.first() else {
            continue;
        };
        let style = (FONT, 12).into_font().color(&BLACK);
        let top = (r as u32 * cell) as i32 + 3;
        root.draw(&Text::new(clip.caption.as_str(), (4, top), style))
            .map_err(|e| anyhow!("{e}"))?;
        let view = SideView::of(first);
        for col in 0..columns {
            let f = if columns > 1 {
                col * (frames.len() - 1) / (columns - 1)
            } else {
                0
            };
            let Some(pose) = frames.get(f) else { continue };
            let Some(root_p) = pose.first() else { continue };
            let centre = view.along(root_p);
            let at = |side: f32, y: f32| {
                let x = (col as f32 + 0.5) * cell as f32 + (side - centre) * cell as f32 * 0.4;
                let y = (r as f32 + 0.95) * cell as f32 - y * cell as f32 * 0.45;
                (x as i32, y as i32)
            };
            draw_pose(&root, pose, parents, view, at, PALETTE[r % PALETTE.len()])?;
        }
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
    drop(root);
    crate::atomic::write(path, &png_bytes(&pixels, w, h)?)
}

/// `w x h` RGB pixels as a PNG file's bytes.
fn png_bytes(pixels: &[u8], w: u32, h: u32) -> anyhow::Result<Vec<u8>> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().context("cannot encode the PNG")?;
    writer
        .write_image_data(pixels)
        .context("cannot encode the PNG")?;
    writer.finish().context("cannot encode the PNG")?;
    Ok(out)
}

/// GIF frame time: 4 hundredths of a second (25 frames a second), a delay every browser
/// honours; each GIF frame shows the source frame nearest its time, so playback runs at
/// the motion's own speed whatever its frame rate.
const GIF_DELAY_CS: u16 = 4;
/// The longest animation drawn: 600 s, the longest completion the CLI makes, at 25 GIF
/// frames a second. A result file claiming a tiny frame rate (or thousands of seconds)
/// would otherwise keep the encoder busy for hours.
const MAX_GIF_FRAMES: usize = 15_000;
/// Width and height of one clip's cell, pixels.
const CELL: (u32, u32) = (200, 250);
/// Band above the cells for captions, and below them for the clock, pixels.
const BAND: u32 = 20;
/// Pixels per metre.
const SCALE: f32 = 115.0;
/// Floor marks every this many metres: they scroll as the figure travels.
const MARK_SPACING: f32 = 0.5;

/// The GIF's one palette: what the frames are drawn with (white, the clip colours, the
/// floor's grey) and a grey ramp for the text's antialiased edges. A fixed palette keeps a
/// pixel's colour the same from frame to frame, which a per-frame quantizer would not.
fn gif_palette() -> Vec<[u8; 3]> {
    let mut p = vec![[255, 255, 255], [160, 160, 160]];
    p.extend(PALETTE.iter().map(|c| [c.0, c.1, c.2]));
    p.extend((0..8u8).map(|i| [i * 32; 3]));
    p
}

/// Index of the palette colour nearest `rgb`.
fn nearest(palette: &[[u8; 3]], rgb: &[u8]) -> u8 {
    let d = |c: &[u8; 3]| -> i32 {
        c.iter()
            .zip(rgb)
            .map(|(a, b)| (i32::from(*a) - i32::from(*b)).pow(2))
            .sum()
    };
    (0..palette.len())
        .min_by_key(|&i| d(&palette[i]))
        .unwrap_or(0) as u8
}

/// Writes the clips side by side as an animated GIF at `path` (atomically), playing at
/// `fps` source frames a second and looping. The view follows each figure along the floor;
/// the floor's marks show how it travels. Returns the number of GIF frames.
pub fn animate(path: &Path, clips: &[Clip], parents: &[i32], fps: f32) -> anyhow::Result<usize> {
    ensure!(!clips.is_empty(), "no results to animate");
    ensure!(
        fps.is_finite() && fps > 0.0,
        "frame rate {fps} is not a positive number"
    );
    ensure!(clips.len() <= 32, "at most 32 results side by side");
    register_fonts()?;
    let longest = clips.iter().map(|c| c.frames.len()).max().unwrap_or(0);
    ensure!(longest > 0, "the results have no frames");
    let seconds = (longest - 1) as f32 / fps;
    let step = f32::from(GIF_DELAY_CS) / 100.0;
    let count = (seconds / step).floor() as usize + 1;
    ensure!(
        count <= MAX_GIF_FRAMES,
        "{longest} frames at {fps} fps play for {seconds:.0} s: an animation is at most {} s; draw a filmstrip (.png) instead",
        MAX_GIF_FRAMES / 25
    );
    let (w, h) = (CELL.0 * clips.len() as u32, CELL.1 + 2 * BAND);
    let views: Vec<SideView> = clips
        .iter()
        .map(|c| SideView::of(c.frames.first().map_or(&[][..], |f| f.as_slice())))
        .collect();

    let palette = gif_palette();
    let flat: Vec<u8> = palette.iter().flatten().copied().collect();
    let mut out = Vec::new();
    let mut encoder =
        gif::Encoder::new(&mut out, w as u16, h as u16, &flat).context("cannot start the GIF")?;
    encoder.set_repeat(gif::Repeat::Infinite)?;
    let mut pixels = vec![0u8; (w * h * 3) as usize];
    let mut indices = Vec::with_capacity((w * h) as usize);
    let ground = (BAND + CELL.1 * 9 / 10) as i32;
    for k in 0..count {
        let t = k as f32 * step;
        {
            let area = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            area.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
            for (c, (clip, view)) in clips.iter().zip(&views).enumerate() {
                let color = PALETTE[c % PALETTE.len()];
                let x0 = (CELL.0 * c as u32) as i32;
                let caption = (FONT, 13).into_font().color(&BLACK);
                area.draw(&Text::new(clip.caption.as_str(), (x0 + 6, 4), caption))
                    .map_err(|e| anyhow!("{e}"))?;
                let f = ((t * fps).round() as usize).min(clip.frames.len().saturating_sub(1));
                let Some(pose) = clip.frames.get(f) else {
                    continue;
                };
                let Some(root_p) = pose.first() else { continue };
                let centre = view.along(root_p);
                let mid = x0 + (CELL.0 / 2) as i32;
                let at = |side: f32, y: f32| {
                    let x = mid as f32 + (side - centre) * SCALE;
                    (x as i32, ground - (y * SCALE) as i32)
                };
                let floor = vec![(x0 + 4, ground), (x0 + CELL.0 as i32 - 4, ground)];
                area.draw(&PathElement::new(floor, RGBColor(160, 160, 160)))
                    .map_err(|e| anyhow!("{e}"))?;
                // Marks at whole multiples of the spacing in the world, within the cell.
                let half = (CELL.0 / 2 - 4) as f32 / SCALE;
                let first = ((centre - half) / MARK_SPACING).ceil() as i32;
                let last = ((centre + half) / MARK_SPACING).floor() as i32;
                for m in first..=last {
                    let (x, _) = at(m as f32 * MARK_SPACING, 0.0);
                    let mark = vec![(x, ground), (x, ground + 6)];
                    area.draw(&PathElement::new(mark, RGBColor(160, 160, 160)))
                        .map_err(|e| anyhow!("{e}"))?;
                }
                draw_pose(&area, pose, parents, *view, at, color)?;
            }
            let clock = format!("{t:.2} s of {seconds:.2} s");
            let style = (FONT, 13).into_font().color(&BLACK);
            let y = (BAND + CELL.1 + 3) as i32;
            area.draw(&Text::new(clock, (6, y), style))
                .map_err(|e| anyhow!("{e}"))?;
            area.present().map_err(|e| anyhow!("{e}"))?;
        }
        indices.clear();
        indices.extend(pixels.chunks_exact(3).map(|p| nearest(&palette, p)));
        let mut frame = gif::Frame::from_indexed_pixels(w as u16, h as u16, &indices, None);
        frame.delay = GIF_DELAY_CS;
        encoder.write_frame(&frame)?;
    }
    encoder.into_inner().context("cannot finish the GIF")?;
    crate::atomic::write(path, &out)?;
    Ok(count)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A two-bone figure (root, hip, foot) standing on the floor, walking along +z at
    /// `speed` metres a frame and swinging its foot.
    fn walker(frames: usize, speed: f32) -> Vec<Vec<[f32; 3]>> {
        (0..frames)
            .map(|f| {
                let z = speed * f as f32;
                let swing = 0.3 * (f as f32 * 0.3).sin();
                vec![
                    [0.0, 1.0, z],
                    [-0.1, 0.9, z],
                    [-0.1, 0.0, z + swing],
                    [0.0, 1.7, z],
                    [0.1, 0.9, z],
                ]
            })
            .collect()
    }

    fn decode(bytes: &[u8]) -> (u16, u16, Vec<(u16, Vec<u8>)>) {
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut d = options.read_info(bytes).unwrap();
        let (w, h) = (d.width(), d.height());
        let mut frames = Vec::new();
        while let Some(f) = d.read_next_frame().unwrap() {
            frames.push((f.delay, f.buffer.to_vec()));
        }
        (w, h, frames)
    }

    #[test]
    fn animation_plays_every_clip_at_its_frame_rate() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.gif");
        let parents = [-1, 0, 1, 0, 0];
        // 2 s at 30 fps, and a shorter clip that holds its last frame.
        let (long, short) = (walker(61, 0.02), walker(31, 0.0));
        let clips = [
            Clip {
                frames: &long,
                caption: "1: cost 0.10".into(),
            },
            Clip {
                frames: &short,
                caption: "2: cost 0.20".into(),
            },
        ];
        let n = animate(&path, &clips, &parents, 30.0).unwrap();
        assert_eq!(n, 51, "2 s at 25 GIF frames a second, both ends");
        let (w, h, frames) = decode(&std::fs::read(&path).unwrap());
        assert_eq!((w, h), (400, 290));
        assert_eq!(frames.len(), n);
        assert!(frames.iter().all(|(delay, _)| *delay == GIF_DELAY_CS));
        // One clip's cell, caption included, the clock below the cells left out.
        let cell = |px: &[u8], c: usize| -> Vec<u8> {
            px.chunks(w as usize * 4)
                .take((BAND + CELL.1) as usize)
                .flat_map(|row| row[c * 800..(c + 1) * 800].to_vec())
                .collect()
        };
        // The figure moves: the first and middle frames differ in the long clip's cell...
        assert_ne!(cell(&frames[0].1, 0), cell(&frames[25].1, 0));
        // ...and the short clip's cell holds its last pose once it has run out.
        assert_ne!(cell(&frames[0].1, 1), cell(&frames[20].1, 1));
        assert_eq!(cell(&frames[40].1, 1), cell(&frames[50].1, 1));
        // Each figure is drawn in its colour in its cell, to the last frame (blue, red).
        let has = |px: Vec<u8>, rgb: [u8; 3]| px.chunks(4).any(|p| p[..3] == rgb);
        for k in [0, 25, 50] {
            assert!(has(cell(&frames[k].1, 0), [0, 0, 255]), "frame {k}");
            assert!(has(cell(&frames[k].1, 1), [255, 0, 0]), "frame {k}");
        }
    }

    #[test]
    fn animation_refuses_what_it_cannot_draw() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.gif");
        let empty: Vec<Vec<[f32; 3]>> = Vec::new();
        let one = walker(3, 0.0);
        let clip = |frames| Clip {
            frames,
            caption: String::new(),
        };
        assert!(animate(&path, &[], &[-1], 30.0).is_err());
        assert!(animate(&path, &[clip(&empty)], &[-1], 30.0).is_err());
        assert!(animate(&path, &[clip(&one)], &[-1], f32::NAN).is_err());
        assert!(animate(&path, &[clip(&one)], &[-1], 0.0).is_err());
        // A tiny frame rate used to keep the encoder busy for good (1e-9 fps: 5e10 GIF frames).
        let e = animate(&path, &[clip(&one)], &[-1], 1e-9)
            .unwrap_err()
            .to_string();
        assert!(e.contains("at most 600 s"), "{e}");
        assert!(!path.exists(), "nothing written on error");
    }
}

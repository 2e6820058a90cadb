//! A small raster canvas for the pictures feedlab writes (lines, bands, 8x8 text),
//! saved as PNG atomically.

use anyhow::{Context, Result};
use std::path::Path;

/// An RGB colour.
pub type Rgb = [u8; 3];

/// An RGB image being drawn.
pub struct Canvas {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
}

impl Canvas {
    /// A white canvas.
    pub fn new(width: usize, height: usize) -> Canvas {
        Canvas { width, height, pixels: vec![255; width * height * 3] }
    }

    /// Blends `colour` into pixel (x, y) with opacity `alpha`.
    pub fn blend(&mut self, x: i64, y: i64, colour: Rgb, alpha: f64) {
        if x < 0 || y < 0 || x as usize >= self.width || y as usize >= self.height {
            return;
        }
        let i = (y as usize * self.width + x as usize) * 3;
        for (c, v) in colour.iter().enumerate() {
            let old = f64::from(self.pixels[i + c]);
            self.pixels[i + c] = (old + (f64::from(*v) - old) * alpha).round() as u8;
        }
    }

    /// Fills a rectangle.
    pub fn fill(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, colour: Rgb, alpha: f64) {
        for y in y0.min(y1)..=y0.max(y1) {
            for x in x0.min(x1)..=x0.max(x1) {
                self.blend(x, y, colour, alpha);
            }
        }
    }

    /// Draws a line of width `thickness` pixels.
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), colour: Rgb, thickness: i64) {
        let steps = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as usize).max(1);
        for s in 0..=steps {
            let u = s as f64 / steps as f64;
            let (x, y) = ((x0 + (x1 - x0) * u).round() as i64, (y0 + (y1 - y0) * u).round() as i64);
            let r = thickness / 2;
            self.fill(x - r, y - r, x - r + thickness - 1, y - r + thickness - 1, colour, 1.0);
        }
    }

    /// Writes `text` with its top-left corner at (x, y), `scale` pixels per font dot.
    pub fn text(&mut self, x: i64, y: i64, text: &str, colour: Rgb, scale: i64) {
        for (i, ch) in text.chars().enumerate() {
            let glyph = font8x8::legacy::BASIC_LEGACY.get(ch as usize).copied().unwrap_or([0; 8]);
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits >> col & 1 == 1 {
                        let px = x + (i as i64 * 8 + col) * scale;
                        let py = y + row as i64 * scale;
                        self.fill(px, py, px + scale - 1, py + scale - 1, colour, 1.0);
                    }
                }
            }
        }
    }

    /// Saves the canvas as a PNG, through a temporary file renamed into place.
    pub fn save_png(&self, path: &Path) -> Result<()> {
        let mut bytes = Vec::new();
        let mut encoder = png::Encoder::new(&mut bytes, self.width as u32, self.height as u32);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder.write_header().with_context(|| format!("encoding {}", path.display()))?;
        writer.write_image_data(&self.pixels).with_context(|| format!("encoding {}", path.display()))?;
        writer.finish().with_context(|| format!("encoding {}", path.display()))?;
        Ok(feedlab_dataset::atomic::write_file(path, &bytes)?)
    }
}

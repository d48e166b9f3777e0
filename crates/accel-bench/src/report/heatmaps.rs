//! PNG heatmaps of per-pixel traversal counters (`heatmaps` in the results file) and the plain
//! shaded image of each heatmap scene (`images`): `heatmaps/<scene>/<spec>_<counter>.png`,
//! `heatmaps/<scene>/shaded.png`, and one colour scale per scene and counter,
//! `heatmaps/<scene>/<counter>_scale.svg`, shared by every structure of the scene so that they
//! compare. Images are upscaled by an integer factor (nearest neighbour) to at least 256 pixels.

use super::style::{text_width, unique_stems, FONT};
use crate::run::schema::{Heatmap, ShadedImage};
use anyhow::{Context, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Smallest side of a written image, in pixels.
pub const MIN_SIDE: usize = 256;

/// Colour of a pixel whose primary ray missed, in the shaded image.
pub const MISS: [u8; 3] = [170, 200, 235];

/// The counters drawn: always nodes and prims, cells and leaves when some structure of the scene
/// has them.
const COUNTERS: [(&str, &str); 4] = [
    ("nodes", "inner nodes visited"),
    ("prims", "ray/triangle tests"),
    ("cells", "grid cells stepped"),
    ("leaves", "leaves visited"),
];

/// One counter of one scene: a row of the scene's heatmap grid.
pub struct CounterRow {
    /// `nodes`, `prims`, `cells`, `leaves`.
    pub counter: &'static str,
    /// What it counts.
    pub what: &'static str,
    /// The top of the scale shared by the scene's structures: the largest count of any pixel of
    /// any structure whose image is not constant (see [`scale_top`]).
    pub max: u32,
    /// Structures whose constant image lies above `max` (brute force's tests: every triangle on
    /// every ray), with that constant; drawn in the top colour.
    pub clipped: Vec<(String, u32)>,
    /// The colour scale.
    pub scale: PathBuf,
    /// One image per structure (the scene's `specs`), `None` where its heatmap is malformed.
    pub images: Vec<Option<PathBuf>>,
}

/// The heatmaps of one scene.
pub struct SceneMaps {
    /// Scene name.
    pub scene: String,
    /// Its folder under `heatmaps/` (the sanitised name, unique).
    pub stem: String,
    /// Image size in the file (before upscaling).
    pub size: (usize, usize),
    /// The shaded image, if the file has one.
    pub shaded: Option<PathBuf>,
    /// Structure specs, in file order.
    pub specs: Vec<String>,
    /// Rows: nodes, prims (and cells, leaves where used).
    pub rows: Vec<CounterRow>,
}

/// The integer upscale factor for an image of `w × h`: the smallest giving at least
/// [`MIN_SIDE`] pixels on the shorter side.
pub fn upscale(w: usize, h: usize) -> usize {
    MIN_SIDE.div_ceil(w.min(h).max(1)).max(1)
}

/// The colour of count `n` on a scale whose top is `max`: viridis of `ln(1 + n) / ln(1 + max)`
/// (a log scale, so that brute force's thousands of tests and a tree's dozens share one).
pub fn color_of(n: u32, max: u32) -> [u8; 3] {
    let t = if max == 0 {
        0.0
    } else {
        (n as f64).ln_1p() / (max as f64).ln_1p()
    };
    let c = colorous::VIRIDIS.eval_continuous(t);
    [c.r, c.g, c.b]
}

/// The top of a scene's shared colour scale for one counter over the structures' `arrays`: the
/// largest count in any image that varies, so that a constant image (brute force tests every
/// triangle on every ray: it says nothing per pixel) does not flatten every other structure's
/// contrast. Constant images above that top are returned as (index, value) and drawn in the top
/// colour; when every image is constant the top is their largest value.
pub fn scale_top(arrays: &[&[u32]]) -> (u32, Vec<(usize, u32)>) {
    let constant = |a: &[u32]| a.iter().all(|&x| Some(&x) == a.first());
    let all = arrays
        .iter()
        .flat_map(|a| a.iter().copied())
        .max()
        .unwrap_or(0);
    let varying = arrays
        .iter()
        .filter(|a| !constant(a))
        .flat_map(|a| a.iter().copied())
        .max();
    match varying {
        Some(top) if top < all => {
            let clipped = arrays
                .iter()
                .enumerate()
                .filter(|(_, a)| constant(a) && a.first().is_some_and(|&x| x > top))
                .map(|(i, a)| (i, a[0]))
                .collect();
            (top, clipped)
        }
        _ => (all, Vec::new()),
    }
}

/// Write `values` (`w × h`, row-major, top row first) as a PNG through `color`, upscaled.
fn write_png<T: Copy>(
    path: &Path,
    w: usize,
    h: usize,
    values: &[T],
    color: impl Fn(T) -> [u8; 3],
) -> Result<()> {
    let k = upscale(w, h);
    let img = image::RgbImage::from_fn((w * k) as u32, (h * k) as u32, |x, y| {
        let (px, py) = (x as usize / k, y as usize / k);
        image::Rgb(color(values[py * w + px]))
    });
    img.save_with_format(path, image::ImageFormat::Png)
        .with_context(|| format!("writing {}", path.display()))
}

/// Whether a heatmap's arrays all hold `width × height` values.
fn well_formed(h: &Heatmap) -> bool {
    let n = h.width * h.height;
    n > 0
        && [&h.nodes, &h.leaves, &h.prims, &h.cells]
            .iter()
            .all(|a| a.len() == n)
}

/// The counter array of a heatmap by name.
fn counter<'a>(h: &'a Heatmap, name: &str) -> &'a [u32] {
    match name {
        "nodes" => &h.nodes,
        "leaves" => &h.leaves,
        "prims" => &h.prims,
        _ => &h.cells,
    }
}

/// The colour scale of one scene and counter: a bar from 0 to `max` with ticks.
fn draw_scale(
    path: &Path,
    scene: &str,
    what: &str,
    max: u32,
    clipped: &[(String, u32)],
) -> Result<()> {
    let (w, h) = (380u32, if clipped.is_empty() { 92u32 } else { 110 });
    let (x0, x1, y0, y1) = (16i32, 364i32, 30i32, 50i32);
    let root = SVGBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE)?;
    root.draw(&Text::new(
        format!("{what} per pixel, {scene}: 0 … {max}"),
        (x0, 8),
        (FONT, 14).into_font(),
    ))?;
    let steps = 120;
    for i in 0..steps {
        let t0 = x0 + (x1 - x0) * i / steps;
        let t1 = x0 + (x1 - x0) * (i + 1) / steps;
        // The count at the middle of this step, on the log scale.
        let frac = (i as f64 + 0.5) / steps as f64;
        let n = ((max as f64).ln_1p() * frac).exp_m1().round() as u32;
        let [r, g, b] = color_of(n, max);
        root.draw(&Rectangle::new(
            [(t0, y0), (t1 + 1, y1)],
            RGBColor(r, g, b).filled(),
        ))?;
    }
    root.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))?;
    let at = |n: f64| -> i32 {
        if max == 0 {
            x0
        } else {
            x0 + ((x1 - x0) as f64 * n.ln_1p() / (max as f64).ln_1p()).round() as i32
        }
    };
    let mut ticks: Vec<u32> = vec![0];
    let mut m = 1u64;
    while m < max as u64 {
        for t in [m, 3 * m] {
            if t < max as u64 {
                ticks.push(t as u32);
            }
        }
        m *= 10;
    }
    let label_w = |n: u32| text_width(&n.to_string(), 12.0) as i32 + 6;
    let xmax = at(max as f64);
    let mut last_right = i32::MIN;
    let font = (FONT, 12).into_font();
    for &t in ticks.iter().chain(std::iter::once(&max)) {
        let x = at(t as f64);
        let half = label_w(t) / 2;
        let is_max = t == max;
        // Leave out a tick whose label would overlap the previous one or the max's.
        if !is_max && (x - half < last_right || x + half > xmax - label_w(max) / 2) {
            continue;
        }
        if is_max && t == 0 && last_right != i32::MIN {
            continue;
        }
        root.draw(&PathElement::new(
            vec![(x, y1), (x, y1 + 5)],
            BLACK.stroke_width(1),
        ))?;
        root.draw(&Text::new(
            t.to_string(),
            (x, y1 + 8),
            font.clone()
                .color(&BLACK)
                .pos(Pos::new(HPos::Center, VPos::Top)),
        ))?;
        last_right = x + half;
    }
    let grey = (FONT, 11).into_font().color(&RGBColor(90, 90, 90));
    root.draw(&Text::new(
        "colour ∝ log(1 + count), viridis",
        (x0, 76),
        grey.clone(),
    ))?;
    if !clipped.is_empty() {
        let list: Vec<String> = clipped.iter().map(|(s, n)| format!("{s} {n}")).collect();
        root.draw(&Text::new(
            format!(
                "top colour also: {} (constant on every pixel)",
                list.join(", ")
            ),
            (x0, 93),
            grey,
        ))?;
    }
    root.present()?;
    Ok(())
}

/// Write every heatmap scene's images into `out/heatmaps/`; returns the scenes (for index.html)
/// and the files written.
pub fn draw(v: &Value, out: &Path) -> Result<(Vec<SceneMaps>, Vec<PathBuf>)> {
    let maps: Vec<Heatmap> = if v["heatmaps"].is_array() {
        serde_json::from_value(v["heatmaps"].clone()).unwrap_or_else(|e| {
            eprintln!("warning: unreadable \"heatmaps\" in the results file ({e}); none drawn");
            Vec::new()
        })
    } else {
        Vec::new()
    };
    let images: Vec<ShadedImage> = if v["images"].is_array() {
        serde_json::from_value(v["images"].clone()).unwrap_or_else(|e| {
            eprintln!("warning: unreadable \"images\" in the results file ({e}); none drawn");
            Vec::new()
        })
    } else {
        Vec::new()
    };
    let mut scenes: Vec<&str> = Vec::new();
    for s in maps
        .iter()
        .map(|h| h.scene.as_str())
        .chain(images.iter().map(|i| i.scene.as_str()))
    {
        if !scenes.contains(&s) {
            scenes.push(s);
        }
    }
    let dirs = unique_stems(scenes.iter().copied());
    let mut written = Vec::new();
    let mut result = Vec::new();
    for (scene, dir_name) in scenes.iter().zip(&dirs) {
        let dir = out.join("heatmaps").join(dir_name);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let mine: Vec<&Heatmap> = maps
            .iter()
            .filter(|h| h.scene == *scene)
            .filter(|h| {
                let ok = well_formed(h);
                if !ok {
                    eprintln!(
                        "warning: heatmap of {} on {} does not hold width × height values; skipped",
                        h.spec, h.scene
                    );
                }
                ok
            })
            .collect();
        let mut size = mine.first().map_or((0, 0), |h| (h.width, h.height));
        let shaded = match images.iter().find(|i| {
            i.scene == *scene && i.width * i.height == i.shade.len() && !i.shade.is_empty()
        }) {
            Some(img) => {
                let p = dir.join("shaded.png");
                write_png(&p, img.width, img.height, &img.shade, |g| {
                    if g == 0 {
                        MISS
                    } else {
                        [g, g, g]
                    }
                })?;
                written.push(p.clone());
                if size == (0, 0) {
                    size = (img.width, img.height);
                }
                Some(p)
            }
            None => None,
        };
        let specs: Vec<String> = mine.iter().map(|h| h.spec.clone()).collect();
        let stems = unique_stems(specs.iter().map(String::as_str));
        let mut rows = Vec::new();
        for (name, what) in COUNTERS {
            let arrays: Vec<&[u32]> = mine.iter().map(|h| counter(h, name)).collect();
            let (max, clipped) = scale_top(&arrays);
            if mine.is_empty() || (max == 0 && !matches!(name, "nodes" | "prims")) {
                continue;
            }
            let clipped = clipped
                .into_iter()
                .map(|(i, n)| (specs[i].clone(), n))
                .collect();
            let clipped: Vec<(String, u32)> = clipped;
            let scale = dir.join(format!("{name}_scale.svg"));
            draw_scale(&scale, scene, what, max, &clipped)?;
            written.push(scale.clone());
            let mut imgs = Vec::new();
            for (h, stem) in mine.iter().zip(&stems) {
                let p = dir.join(format!("{stem}_{name}.png"));
                write_png(&p, h.width, h.height, counter(h, name), |n| {
                    color_of(n, max)
                })?;
                written.push(p.clone());
                imgs.push(Some(p));
            }
            rows.push(CounterRow {
                counter: name,
                what,
                max,
                clipped,
                scale,
                images: imgs,
            });
        }
        result.push(SceneMaps {
            scene: scene.to_string(),
            stem: dir_name.clone(),
            size,
            shaded,
            specs,
            rows,
        });
    }
    Ok((result, written))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_scale_runs_from_dark_to_bright() {
        assert_eq!(
            color_of(0, 100),
            [0x44, 0x01, 0x54],
            "viridis starts dark purple"
        );
        let top = color_of(100, 100);
        assert!(top[0] > 200 && top[1] > 200, "viridis ends yellow: {top:?}");
        assert_eq!(color_of(5, 0), color_of(0, 0));
        // Log scale: 10 of 1000 is a third of the way up, well above the linear 1 %.
        let mid = color_of(10, 1000);
        assert_ne!(mid, color_of(0, 1000));
    }

    #[test]
    fn a_constant_image_above_the_others_does_not_set_the_scale() {
        let bf = [3674u32; 4];
        let kd = [3u32, 10, 52, 7];
        let grid = [0u32, 0, 0, 0];
        let (top, clipped) = scale_top(&[&bf, &kd, &grid]);
        assert_eq!(top, 52);
        assert_eq!(clipped, [(0, 3674)]);
        // Clipped pixels take the top colour.
        assert_eq!(color_of(3674, 52), color_of(52, 52));
        // A constant image within the range is not clipped.
        let (top, clipped) = scale_top(&[&[5u32; 4], &kd]);
        assert_eq!((top, clipped.len()), (52, 0));
        // Every image constant: the largest value.
        assert_eq!(scale_top(&[&[4u32; 2], &[9u32; 2]]), (9, Vec::new()));
        assert_eq!(scale_top(&[]), (0, Vec::new()));
    }

    #[test]
    fn upscale_reaches_256_pixels() {
        assert_eq!(upscale(48, 48), 6);
        assert_eq!(upscale(16, 16), 16);
        assert_eq!(upscale(256, 256), 1);
        assert_eq!(upscale(300, 300), 1);
        for n in [1, 7, 48, 96, 255] {
            assert!(n * upscale(n, n) >= MIN_SIDE);
        }
    }

    #[test]
    fn pngs_keep_rows_top_first() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.png");
        // 2 × 1: left pixel 0, right pixel max.
        write_png(&p, 2, 1, &[0u32, 9], |n| color_of(n, 9)).unwrap();
        let img = image::open(&p).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (512, 256));
        assert_eq!(img.get_pixel(0, 0).0, color_of(0, 9));
        assert_eq!(img.get_pixel(255, 255).0, color_of(0, 9));
        assert_eq!(img.get_pixel(256, 0).0, color_of(9, 9));
        // 1 × 2: the first value is the top row.
        write_png(&p, 1, 2, &[0u8, 200], |g| [g, g, g]).unwrap();
        let img = image::open(&p).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (256, 512));
        assert_eq!(img.get_pixel(10, 10).0, [0, 0, 0]);
        assert_eq!(img.get_pixel(10, 500).0, [200, 200, 200]);
    }
}

//! A small flat-shaded, z-buffered orthographic renderer for part pictures (PNG).

use glam::DVec3;
use granmix_tool::TriMesh;
use std::path::Path;

/// Renders `mesh` seen from direction `view` (towards the part) into a `w × h` RGB image.
pub fn render(mesh: &TriMesh, view: DVec3, w: usize, h: usize, colour: [f64; 3]) -> Vec<u8> {
    let fwd = view.normalize();
    let right = fwd.cross(DVec3::Z).normalize_or(DVec3::X);
    let up = right.cross(fwd);
    let project = |p: DVec3| (p.dot(right), p.dot(up), p.dot(fwd));
    let (mut lo, mut hi) = ((f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY));
    for v in &mesh.vertices {
        let (x, y, _) = project(*v);
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    }
    let scale = 0.9 * (w as f64 / (hi.0 - lo.0)).min(h as f64 / (hi.1 - lo.1));
    let cx = 0.5 * (lo.0 + hi.0);
    let cy = 0.5 * (lo.1 + hi.1);
    let to_px = |x: f64, y: f64| (w as f64 / 2.0 + (x - cx) * scale, h as f64 / 2.0 - (y - cy) * scale);
    let mut img = vec![255u8; w * h * 3];
    let mut depth = vec![f64::INFINITY; w * h];
    let light = (-fwd + up * 0.6 + right * 0.3).normalize();
    for t in 0..mesh.triangles.len() {
        let c = mesh.corners(t);
        let n = mesh.area_normal(t).normalize_or_zero();
        // Two-sided shading: vessel walls are seen from outside and inside.
        let shade = 0.25 + 0.75 * n.dot(light).abs();
        let p: Vec<(f64, f64, f64)> = c
            .iter()
            .map(|v| {
                let (x, y, z) = project(*v);
                let (px, py) = to_px(x, y);
                (px, py, z)
            })
            .collect();
        let (x0, x1) = (
            p.iter().map(|q| q.0).fold(f64::INFINITY, f64::min),
            p.iter().map(|q| q.0).fold(f64::NEG_INFINITY, f64::max),
        );
        let (y0, y1) = (
            p.iter().map(|q| q.1).fold(f64::INFINITY, f64::min),
            p.iter().map(|q| q.1).fold(f64::NEG_INFINITY, f64::max),
        );
        let area = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[2].0 - p[0].0) * (p[1].1 - p[0].1);
        if area.abs() < 1e-12 {
            continue;
        }
        for py in (y0.floor().max(0.0) as usize)..=(y1.ceil().min(h as f64 - 1.0) as usize) {
            for px in (x0.floor().max(0.0) as usize)..=(x1.ceil().min(w as f64 - 1.0) as usize) {
                let (sx, sy) = (px as f64 + 0.5, py as f64 + 0.5);
                let w0 = ((p[1].0 - sx) * (p[2].1 - sy) - (p[2].0 - sx) * (p[1].1 - sy)) / area;
                let w1 = ((p[2].0 - sx) * (p[0].1 - sy) - (p[0].0 - sx) * (p[2].1 - sy)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * p[0].2 + w1 * p[1].2 + w2 * p[2].2;
                let k = py * w + px;
                if z < depth[k] {
                    depth[k] = z;
                    for ch in 0..3 {
                        img[3 * k + ch] = (255.0 * colour[ch] * shade).clamp(0.0, 255.0) as u8;
                    }
                }
            }
        }
    }
    img
}

/// Writes an RGB image as PNG.
pub fn write_png(path: &Path, img: &[u8], w: usize, h: usize) -> granmix::Result<()> {
    granmix_io::atomic::write_with(path, |file| {
        let mut enc = png::Encoder::new(file, w as u32, h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc.write_header().map_err(std::io::Error::other)?;
        writer.write_image_data(img).map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    })
    .map_err(granmix::Error::from)
}

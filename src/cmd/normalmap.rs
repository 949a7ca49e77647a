//! `lightbake normalmap`.

use anyhow::{bail, Context, Result};

use crate::cli::NormalmapArgs;

pub(crate) fn run(args: NormalmapArgs) -> Result<()> {
    let NormalmapArgs { height, out, strength, derivative, clamp } = args;
    use lightbake_geometry::normalmap::*;
    let img = image::open(&height)
        .with_context(|| format!("{}: cannot read height map", height.display()))?;
    let g = img.to_luma16();
    let (w, h) = g.dimensions();
    if w == 0 || h == 0 {
        bail!("{}: height map has zero size", height.display());
    }
    let hm: Vec<f32> = g.pixels().map(|p| p.0[0] as f32 / 65535.0).collect();
    let d = match derivative.as_str() {
        "forward" => Derivative::Forward,
        "central" => Derivative::Central,
        "sobel" => Derivative::Sobel,
        o => bail!("--derivative must be forward, central or sobel, got {o:?}"),
    };
    let n = height_to_normal(
        &hm,
        w as usize,
        h as usize,
        &NormalMapOptions {
            strength,
            derivative: d,
            border: if clamp { Border::Clamp } else { Border::Wrap },
        },
    );
    let mut o = image::RgbImage::new(w, h);
    for (p, n) in o.pixels_mut().zip(&n) {
        p.0 = encode_normal(*n);
    }
    let mut buf = std::io::Cursor::new(Vec::new());
    o.write_to(&mut buf, image::ImageFormat::Png)?;
    lightbake_scene::write_atomic(&out, buf.get_ref())?;
    println!("wrote {}", out.display());
    Ok(())
}

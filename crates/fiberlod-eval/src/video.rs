//! Videos from frame sequences: H.264 MP4 through `ffmpeg` where it is
//! installed, else animated PNG (APNG, which every current browser plays),
//! and the labelled side-by-side grid of several sequences.

use crate::plot::{text_width, Canvas};
use std::path::{Path, PathBuf};
use std::process::Command;

/// How videos are written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Encoder {
    /// H.264 MP4 (`libx264`, yuv420p, CRF 18) by this `ffmpeg` binary.
    Ffmpeg(PathBuf),
    /// Animated PNG, lossless, written by the `png` crate.
    Apng,
}

impl Encoder {
    /// `ffmpeg` on the `PATH` if it runs and has `libx264`, else APNG.
    pub fn detect() -> Encoder {
        let ffmpeg = PathBuf::from("ffmpeg");
        let ok = Command::new(&ffmpeg)
            .args(["-hide_banner", "-encoders"])
            .output()
            .is_ok_and(|o| o.status.success() && String::from_utf8_lossy(&o.stdout).contains("libx264"));
        if ok {
            Encoder::Ffmpeg(ffmpeg)
        } else {
            Encoder::Apng
        }
    }

    /// The videos' file extension.
    pub fn extension(&self) -> &'static str {
        match self {
            Encoder::Ffmpeg(_) => "mp4",
            Encoder::Apng => "png",
        }
    }

    /// What the report says about the encoding.
    pub fn describe(&self) -> String {
        match self {
            Encoder::Ffmpeg(p) => format!("H.264 MP4 by {} (libx264, yuv420p, CRF 18)", p.display()),
            Encoder::Apng => "animated PNG (ffmpeg with libx264 was not found; install it for MP4)".into(),
        }
    }

    /// Encodes the `count` PNG frames `frames/00000.png`, `00001.png`, …
    /// (RGB8, all one size, as [`frame_name`] names them) at `fps` frames
    /// per second into the video file `out`.
    pub fn encode(&self, frames: &Path, count: usize, fps: u32, out: &Path) -> Result<(), String> {
        if count == 0 {
            return Err("a video needs at least one frame".into());
        }
        match self {
            Encoder::Apng => {
                let mut rgb = Vec::with_capacity(count);
                let mut size = (0, 0);
                for i in 0..count {
                    let p = frames.join(frame_name(i));
                    let bytes = fiberlod::fs::read_regular(&p, fiberlod::fs::MAX_INPUT).map_err(|e| e.to_string())?;
                    let img = image::load_from_memory(&bytes).map_err(|e| format!("{}: {e}", p.display()))?.to_rgb8();
                    size = img.dimensions();
                    rgb.push(img.into_raw());
                }
                let bytes = apng(&rgb, size.0, size.1, fps)?;
                std::fs::write(out, bytes).map_err(|e| format!("{}: {e}", out.display()))
            }
            Encoder::Ffmpeg(bin) => {
                let o = Command::new(bin)
                    .args(["-hide_banner", "-loglevel", "error", "-y", "-framerate", &fps.to_string(), "-i"])
                    .arg(frames.join("%05d.png"))
                    .args(["-frames:v", &count.to_string()])
                    // libx264's yuv420p needs even sizes.
                    .args(["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p"])
                    .args(["-crf", "18", "-movflags", "+faststart", "-f", "mp4"])
                    .arg(out)
                    .output()
                    .map_err(|e| format!("{}: {e}", bin.display()))?;
                if !o.status.success() {
                    return Err(format!("{} failed: {}", bin.display(), String::from_utf8_lossy(&o.stderr).trim()));
                }
                Ok(())
            }
        }
    }
}

/// The file name of frame `i` in a frames folder: `00000.png`.
pub fn frame_name(i: usize) -> String {
    format!("{i:05}.png")
}

/// An animated PNG of `frames`, looping forever.
fn apng(frames: &[Vec<u8>], w: u32, h: u32, fps: u32) -> Result<Vec<u8>, String> {
    let mut bytes = Vec::new();
    let e = |e: png::EncodingError| format!("animated PNG: {e}");
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_animated(frames.len() as u32, 0).map_err(e)?;
        enc.set_frame_delay(1, fps.clamp(1, u16::MAX as u32) as u16).map_err(e)?;
        let mut writer = enc.write_header().map_err(e)?;
        for f in frames {
            writer.write_image_data(f).map_err(e)?;
        }
        writer.finish().map_err(e)?;
    }
    Ok(bytes)
}

/// The label band's height above each tile of [`grid`].
const LABEL_H: u32 = 16;

/// `tiles` (name, RGB8 image of `w × h`) laid out left to right, top to
/// bottom, `columns` to a row, each under its name: one frame of a
/// side-by-side video. Returns the grid's size and pixels.
pub fn grid(tiles: &[(&str, &[u8])], w: u32, h: u32, columns: u32) -> (u32, u32, Vec<u8>) {
    let columns = columns.clamp(1, tiles.len().max(1) as u32);
    let rows = (tiles.len() as u32).div_ceil(columns).max(1);
    let (cw, ch) = (w + 2, h + LABEL_H + 2);
    let mut c = Canvas::new(columns * cw, rows * ch, [16, 16, 16]);
    for (i, (name, px)) in tiles.iter().enumerate() {
        let (x, y) = ((i as u32 % columns) * cw + 1, (i as u32 / columns) * ch + 1);
        let scale = if text_width(name, 2) + 4 <= w { 2 } else { 1 };
        c.text(x as i32 + 3, y as i32 + 3, name, scale, [230, 230, 230]);
        c.blit(x as i32, (y + LABEL_H) as i32, w, h, px);
    }
    (c.w, c.h, c.px)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` frames of `w × h` written as PNGs into a fresh temporary folder.
    fn frames(tag: &str, n: usize, w: u32, h: u32) -> (PathBuf, Vec<Vec<u8>>) {
        let dir = std::env::temp_dir().join(format!("fiberlod-video-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let f: Vec<Vec<u8>> =
            (0..n).map(|i| (0..w * h * 3).map(|j| ((j as usize * 7 + i * 40) % 256) as u8).collect()).collect();
        for (i, px) in f.iter().enumerate() {
            fiberlod::image::save_rgb8_png(&dir.join(frame_name(i)), w, h, px).unwrap();
        }
        (dir, f)
    }

    /// The APNG holds every frame and decodes back to them.
    #[test]
    fn apng_round_trips() {
        let (dir, f) = frames("apng", 3, 6, 4);
        let out = dir.join("v.png");
        Encoder::Apng.encode(&dir, 3, 24, &out).unwrap();
        let bytes = std::fs::read(&out).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        let mut r = png::Decoder::new(std::io::Cursor::new(&bytes)).read_info().unwrap();
        assert_eq!(r.info().animation_control().map(|a| a.num_frames), Some(3));
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        for want in &f {
            r.next_frame(&mut buf).unwrap();
            assert_eq!(&buf[..want.len()], &want[..]);
        }
    }

    /// Where ffmpeg is installed, it makes an MP4 (an `ftyp` box) of an
    /// odd-sized sequence.
    #[test]
    fn ffmpeg_writes_an_mp4_where_installed() {
        let enc = Encoder::detect();
        if enc == Encoder::Apng {
            eprintln!("ffmpeg with libx264 not found: only APNG is tested");
            return;
        }
        let (dir, _) = frames("mp4", 4, 15, 9);
        let out = dir.join("v.mp4");
        let r = enc.encode(&dir, 4, 24, &out);
        let bytes = std::fs::read(&out);
        let _ = std::fs::remove_dir_all(&dir);
        r.unwrap();
        assert_eq!(&bytes.unwrap()[4..8], b"ftyp");
    }

    /// The grid places each tile under its label, row by row.
    #[test]
    fn grid_lays_out_tiles_with_labels() {
        let a = vec![255u8; 10 * 8 * 3];
        let b = vec![0u8; 10 * 8 * 3];
        let (gw, gh, px) = grid(&[("a", &a), ("b", &b), ("c", &a)], 10, 8, 2);
        assert_eq!((gw, gh), (2 * 12, 2 * (8 + LABEL_H + 2)));
        let at = |x: u32, y: u32| &px[((y * gw + x) * 3) as usize..][..3];
        assert_eq!(at(1, 1 + LABEL_H), [255, 255, 255]);
        assert_eq!(at(13, 1 + LABEL_H), [0, 0, 0]);
        assert_eq!(at(1, 8 + LABEL_H + 2 + 1 + LABEL_H), [255, 255, 255]);
    }
}

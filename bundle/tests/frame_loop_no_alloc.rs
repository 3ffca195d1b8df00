//! The replay frame loop must not allocate: reading PGM frames through a
//! [`FrameReader`] or [`read_frame_into`] into a caller-owned image is checked with a counting allocator, counting
//! the test's own thread only (so that other tests' threads do not disturb it).

#![allow(clippy::unwrap_used)]

use irfront_bundle::{Bundle, BundleWriter, FrameReader, parse_rig, read_frame_into};
use irfront_core::Image;
use irfront_testkit::CountingAllocator;

#[global_allocator]
static A: CountingAllocator = CountingAllocator::new();

const RIG: &str = r#"
[camera]
width = 320
height = 256
fx = 900
fy = 900
cx = 159.5
cy = 127.5
[model]
chord_mm = 1372
le_x0_mm = 0
le_dxdz = 0
[[fiducial]]
corners_mm = [[120, 0, 150], [171, 0, 150], [171, 0, 201], [120, 0, 201]]
[[fiducial]]
corners_mm = [[120, 0, -201], [171, 0, -201], [171, 0, -150], [120, 0, -150]]
[[fiducial]]
corners_mm = [[1060, 0, -25], [1111, 0, -25], [1111, 0, 26], [1060, 0, 26]]
[grid]
x_min_mm = 205
x_max_mm = 1029
z_min_mm = -203
z_max_mm = 203
pitch_mm = 2
"#;

#[test]
fn reading_pgm_frames_allocates_nothing() {
    let root = std::env::temp_dir().join(format!("irfront-bundle-noalloc-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let rig = parse_rig(RIG, std::path::Path::new("rig.toml")).unwrap();
    let (w, h) = (rig.camera.width, rig.camera.height);
    let mut wr = BundleWriter::create(&root, &rig).unwrap();
    for i in 0..8u16 {
        let img = Image::from_vec(w, h, (0..w * h).map(|p| p as u16 ^ i).collect()).unwrap();
        wr.add_frame(&format!("f{i}.pgm"), &img, f64::from(i), 0, -20.0)
            .unwrap();
    }
    for (k, t) in [0.0, 10.0, 20.0].into_iter().enumerate() {
        for j in 0..8 {
            wr.add_plate(&format!("p{k}{j}.pgm"), &Image::new(w, h, 1000u16), t)
                .unwrap();
        }
    }
    wr.finish().unwrap();
    let bundle = Bundle::open(&root).unwrap();
    let mut reader = FrameReader::new();
    let mut img = Image::new(w, h, 0u16);
    // Warm-up frame (first use of every buffer).
    reader.read_frame(&bundle, 0, &mut img).unwrap();
    let scratch = reader.scratch_bytes();
    let paths: Vec<_> = (0..bundle.frames.len())
        .map(|i| bundle.frame_path(i))
        .collect();

    let mut sum = 0u64;
    let ((), n) = A.count_in_thread(|| {
        for _ in 0..3 {
            for i in 0..bundle.frames.len() {
                reader.read_frame(&bundle, i, &mut img).unwrap();
                sum += u64::from(img.get(5, 7));
            }
            for i in 0..bundle.plates.len() {
                reader.read_plate(&bundle, i, &mut img).unwrap();
            }
            // The stateless convenience streams through a stack buffer: no allocation either.
            for p in &paths {
                read_frame_into(p, &mut img).unwrap();
                sum += u64::from(img.get(9, 3));
            }
        }
    });
    std::fs::remove_dir_all(&root).unwrap();
    assert!(sum > 0);
    assert_eq!(n, 0, "the frame loop allocated {n} times");
    assert_eq!(reader.scratch_bytes(), scratch);

    // The counter itself works: a deliberate allocation is seen.
    let (v, n) = A.count_in_thread(|| std::hint::black_box(vec![1u8; 64]));
    assert_eq!(v.len(), 64);
    assert_eq!(n, 1);
}

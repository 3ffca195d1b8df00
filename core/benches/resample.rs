//! Map build + Lanczos remap, 1024² sensor → 1649×813 grid (FORMAT.md's example grid),
//! with 1 and 2 threads. `cargo bench -p irfront-core --bench resample`.
//!
//! Also writes the map and source image to `$TMPDIR/irfront_remap_{mapx,mapy,src}.f32`
//! (raw little-endian f32) for `opencv_remap.py`, the cv2.remap side by side.

use std::time::Instant;

use irfront_core::camera::CameraModel;
use irfront_core::grid::Grid;
use irfront_core::image::Image;
use irfront_core::kernels::Isa;
use irfront_core::resample::{GridMap, Lanczos};
use irfront_core::rig::GridSpec;
use irfront_core::surface::Surface;
use irfront_core::transform::Pose;
use irfront_testkit::bench::thread_cpu_ns;
use nalgebra::{Matrix3, Rotation3, Vector3};

/// (minimum wall ms, minimum calling-thread CPU ms) per call. The machine is shared
/// and loaded: the minima over the calls are the least-disturbed figures.
fn time<F: FnMut()>(n: usize, mut f: F) -> (f64, f64) {
    f();
    let (mut wall, mut cpu) = (f64::MAX, u64::MAX);
    for _ in 0..n {
        let (c, t) = (thread_cpu_ns(), Instant::now());
        f();
        wall = wall.min(t.elapsed().as_secs_f64() * 1e3);
        cpu = cpu.min(thread_cpu_ns() - c);
    }
    (wall, cpu as f64 * 1e-6)
}

fn main() {
    let cam = CameraModel {
        fx: 2800.0,
        fy: 2800.0,
        cx: 511.5,
        cy: 511.5,
        dist: [-0.05, 0.01, 0.0005, -0.0003, 0.0, 0.0, 0.0, 0.0],
        width: 1024,
        height: 1024,
    };
    // Camera ~2.8 m from the plane, looking at the grid centre, slightly rolled/pitched.
    let base = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    let tilt = Rotation3::from_euler_angles(0.02, -0.03, 0.05).into_inner();
    let r = tilt * base;
    let t = Vector3::new(0.0, 0.0, 2800.0) - r * Vector3::new(617.0, 0.0, 0.0);
    let pose = Pose::from_rt(&r, t);
    let grid = Grid::from(&GridSpec {
        x_min_mm: 205.0,
        x_max_mm: 1029.0,
        z_min_mm: -203.0,
        z_max_mm: 203.0,
        pitch_mm: 0.5,
    });
    let mut src = Image::new(1024, 1024, 0.0f32);
    for y in 0..1024 {
        for x in 0..1024 {
            let v = ((x as f32) * 0.05).sin() * ((y as f32) * 0.031).cos() + (x ^ y) as f32 * 1e-4;
            src.set(x, y, v);
        }
    }
    let mut map = GridMap::for_grid(grid);
    let mut dst = Image::new(grid.width, grid.height, 0.0f32);
    let surface = Surface::plane();
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        pool.install(|| {
            let (tb, cb) = time(20, || map.build(&cam, &pose, &surface));
            println!(
                "map build {}x{} ({} valid), {threads} thread(s): {tb:.2} ms min wall, {cb:.2} ms min CPU of calling thread",
                grid.width,
                grid.height,
                map.valid_count()
            );
            let (ti, ci) = time(20, || map.build_interpolated(&cam, &pose, &surface, 0.01));
            println!(
                "map build_interpolated (0.01 px), {threads} thread(s): {ti:.2} ms min wall, {ci:.2} ms min CPU of calling thread"
            );
            map.build(&cam, &pose, &surface);
            for isa in Isa::available() {
                let mut l = Lanczos::new(3).expect("a");
                l.set_isa(isa.isa()).expect("isa");
                let (tr, cr) = time(20, || l.remap(&src, &map, &mut dst).expect("remap"));
                let mut m = GridMap::for_grid(grid);
                m.set_isa(isa.isa()).expect("isa");
                let (tb, cb) = time(20, || m.build(&cam, &pose, &surface));
                println!(
                    "{:?}: lanczos3 {tr:.2} ms wall / {cr:.2} ms CPU; exact map {tb:.2} / {cb:.2} ms ({threads} thread(s), minima)",
                    isa.isa()
                );
            }
            for a in [3usize, 4] {
                let l = Lanczos::new(a).expect("a");
                let (tr, cr) = time(20, || l.remap(&src, &map, &mut dst).expect("remap"));
                println!(
                    "lanczos{a} remap 1024² → {}x{}, {threads} thread(s): {tr:.2} ms min wall, {cr:.2} ms min CPU of calling thread",
                    grid.width, grid.height
                );
            }
        });
    }
    let dir = std::env::temp_dir();
    let write = |name: &str, v: &[f32]| {
        let bytes: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        std::fs::write(dir.join(name), bytes).expect("write");
    };
    let mx: Vec<f32> = map
        .positions()
        .iter()
        .map(|p| if p[0].is_finite() { p[0] } else { -1e4 })
        .collect();
    let my: Vec<f32> = map
        .positions()
        .iter()
        .map(|p| if p[1].is_finite() { p[1] } else { -1e4 })
        .collect();
    write("irfront_remap_mapx.f32", &mx);
    write("irfront_remap_mapy.f32", &my);
    write("irfront_remap_src.f32", src.as_slice());
    println!(
        "map written to {} ({}x{})",
        dir.display(),
        grid.width,
        grid.height
    );
}

//! The frame loop of the resample, front, statistics and burst stages must not
//! allocate: a counting global allocator checks it after one warm-up frame.

use irfront_core::burst::{BurstAverager, HumanImage};
use irfront_core::camera::CameraModel;
use irfront_core::front::FrontDetector;
use irfront_core::front::synth::{FrontShape, Synth};
use irfront_core::image::Image;
use irfront_core::pipeline::MAX_FRAMES_PER_BURST;
use irfront_core::records::{BurstSummary, FrontLine};
use irfront_core::resample::{GridMap, Lanczos};
use irfront_core::stats::{BurstStats, FrameStats};
use irfront_core::surface::Surface;
use irfront_core::transform::Pose;
use irfront_testkit::CountingAllocator;

#[global_allocator]
static A: CountingAllocator = CountingAllocator::new();

#[test]
fn frame_loop_does_not_allocate() {
    let s = Synth {
        pitch: 0.5,
        x_range: (400.0, 600.0),
        z_half: 30.0,
        front: FrontShape::Sawtooth(500.0),
        wedge: None,
        noise: 0.01,
        seed: 3,
    };
    let rig = s.rig(&[10.0, -10.0]);
    let img = s.field();
    let g = s.grid();
    let cam = CameraModel::from(&rig.camera);
    let r = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    let pose = Pose::from_rt(&r, nalgebra::Vector3::new(-500.0, 0.0, 2800.0));
    let sensor = Image::new(1024, 1024, 0.1f32);
    let surface = Surface::plane();

    let mut map = GridMap::new(&rig);
    let lanczos = Lanczos::new(3).expect("test");
    let mut remapped = Image::new(g.width, g.height, 0.0f32);
    let mut det = FrontDetector::new(&rig.to_valid().expect("valid rig")).expect("test");
    let mut front = FrontLine::new(g.height);
    let mut fs = FrameStats::for_rig(&rig).expect("test");
    let mut bs = BurstStats::for_rig(&rig).expect("test");
    let mut avg = BurstAverager::new(g.width, g.height);
    let mut avg_img = Image::new(g.width, g.height, 0.0f32);
    let mut human = HumanImage::new(g, 10.0).expect("test");
    let mut human_img = Image::new(g.width, g.height, 0u16);
    let mut median_front = FrontLine::new(g.height);
    let mut summary = BurstSummary::empty(MAX_FRAMES_PER_BURST);
    let scratch0 = det.scratch_bytes();
    bs.reset(0);

    // Inside a dedicated pool, as the runtime's processing thread runs the pipeline, and
    // inside one `install`: a caller outside the pool goes through rayon's injector
    // queue, which allocates a block now and then (seen as a rare failure under load).
    // Two warm-up frames first, so the workers' deques reach their working capacity.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("test");
    let (before, after) = pool.install(|| {
        let mut frame = |k: usize| {
            map.build(&cam, &pose, &surface);
            lanczos.remap(&sensor, &map, &mut remapped).expect("test");
            det.detect(&img, &mut front).expect("test");
            let f = fs.compute(&front);
            bs.add_frame(k as f64, Some((&front, &f)), 1.0);
            avg.add(&img).expect("test");
        };
        frame(0);
        frame(1);
        let before = A.allocations();
        for k in 2..5 {
            frame(k);
        }
        avg.average(&mut avg_img).expect("test");
        bs.median_front(&mut median_front);
        bs.finish(&mut summary);
        human
            .render(&avg_img, &median_front, None, &mut human_img)
            .expect("test");
        (before, A.allocations())
    });
    let n = after - before;
    assert_eq!(n, 0, "allocations in the frame loop");
    assert_eq!(det.scratch_bytes(), scratch0);
    assert_eq!(summary.n_used, 5);
    assert!(summary.dominant_xc.is_finite());
}

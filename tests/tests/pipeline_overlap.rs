#![allow(clippy::unwrap_used)]
//! The overlapped pipeline (`Pipeline::push_frame`: a frame's registration alongside the
//! front detection of the frame before) gives every frame and burst the same output as
//! `Pipeline::process_frame`, bit for bit: on a vibrating flight sequence of two bursts
//! with a frame that has no pose (blank: tracking is lost and must be found again) and
//! a frame of the wrong size (skipped with an error both ways), in a two-thread pool as
//! the runtime runs it.

use irfront_core::Image;
use irfront_core::pipeline::{BurstProducts, FrameMeta, FrameOutput, Pipeline};
use irfront_sim::{SimCamera, SimOptions};

/// FNV-1a over the bits of a plane (NaN payloads included).
fn hash_f32(img: &Image<f32>) -> u64 {
    img.as_slice().iter().fold(0xcbf2_9ce4_8422_2325, |h, v| {
        (h ^ u64::from(v.to_bits())).wrapping_mul(0x0100_0000_01b3)
    })
}

fn hash_u16(img: &Image<u16>) -> u64 {
    img.as_slice().iter().fold(0xcbf2_9ce4_8422_2325, |h, v| {
        (h ^ u64::from(*v)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// Everything a frame's output says but the timings (`{:?}` of a float is exact).
fn frame_print(o: &FrameOutput<'_>) -> String {
    format!(
        "frame {:?} pose {:?} front {:?} stats {:?} radiometry {:?} candidates {} grid {:016x}",
        o.meta,
        o.pose,
        o.front,
        o.stats,
        o.radiometry,
        o.n_candidates,
        hash_f32(o.grid_image)
    )
}

fn burst_print(p: &BurstProducts<'_>) -> String {
    format!(
        "burst {:?} average {:016x} human {:016x} front {:?} pdf {:?} faults {:?}",
        p.summary,
        hash_f32(p.average),
        hash_u16(p.human),
        p.front,
        p.pdf,
        p.faults
    )
}

/// The sequence: two bursts of a vibrating flight, frame 2 blank (no pose), frame 6 of
/// the wrong size.
fn frames() -> (
    irfront_core::rig::ValidRig,
    irfront_core::radiometry::RadiometricCalibration,
    Vec<(Image<u16>, FrameMeta)>,
) {
    let opts = SimOptions {
        seed: 11,
        bursts: 2,
        frames_per_burst: 5,
        sensor_px: Some(384),
        jitter: Some((0.3, 3.0)),
        ..SimOptions::default()
    };
    let mut cam = SimCamera::new("flight", opts).unwrap();
    let rig = cam.rig().clone();
    let calib = irfront_calib::radiometric::fit_rendered(cam.plates()).unwrap();
    let (w, h) = (rig.camera.width, rig.camera.height);
    let mut out = Vec::new();
    for i in 0..cam.n_frames() {
        let mut raw = Image::new(w, h, 0u16);
        let info = cam.render_frame(i, &mut raw);
        let meta = info.meta(i);
        match i {
            2 => raw.fill(0),
            6 => raw = Image::new(w / 2, h, 0),
            _ => {}
        }
        out.push((raw, meta));
    }
    (rig.to_valid().unwrap(), calib, out)
}

#[test]
fn overlapped_frames_give_the_sequential_outputs_bit_for_bit() {
    let (rig, calib, frames) = frames();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let (sequential, overlapped) = pool.install(|| {
        let mut seq = Vec::new();
        let mut pipe = Pipeline::new(&rig, &calib).unwrap();
        let mut burst = frames[0].1.burst;
        for (raw, meta) in &frames {
            if meta.burst != burst {
                seq.push(burst_print(&pipe.finish_burst().unwrap()));
                burst = meta.burst;
            }
            seq.push(match pipe.process_frame(raw, *meta) {
                Ok(o) => frame_print(&o),
                Err(e) => format!("frame {} skipped: {e}", meta.index),
            });
        }
        seq.push(burst_print(&pipe.finish_burst().unwrap()));

        let mut ovl = Vec::new();
        let mut pipe = Pipeline::new(&rig, &calib).unwrap();
        let mut burst = frames[0].1.burst;
        let mut held = 0;
        for (raw, meta) in &frames {
            if meta.burst != burst {
                if let Some(r) = pipe.flush() {
                    ovl.push(frame_print(&r.unwrap()));
                }
                ovl.push(burst_print(&pipe.finish_burst().unwrap()));
                burst = meta.burst;
            }
            let p = pipe.push_frame(raw, *meta);
            if let Some(r) = p.previous {
                ovl.push(frame_print(&r.unwrap()));
            }
            if let Err(e) = p.registered {
                ovl.push(format!("frame {} skipped: {e}", meta.index));
            }
            held += usize::from(pipe.holds_frame());
        }
        if let Some(r) = pipe.flush() {
            ovl.push(frame_print(&r.unwrap()));
        }
        ovl.push(burst_print(&pipe.finish_burst().unwrap()));
        // Every frame but the skipped one was held once.
        assert_eq!(held, frames.len() - 1);
        (seq, ovl)
    });
    assert_eq!(sequential.len(), frames.len() + 2);
    assert!(
        sequential[2].contains("Err("),
        "the blank frame has no pose: {}",
        sequential[2]
    );
    assert!(sequential[7].contains("skipped"), "{}", sequential[7]);
    assert!(
        sequential[3].contains("Ok(PoseEstimate"),
        "tracking found again"
    );
    for (i, (a, b)) in sequential.iter().zip(&overlapped).enumerate() {
        assert_eq!(a, b, "entry {i} differs");
    }
    assert_eq!(sequential.len(), overlapped.len());
}

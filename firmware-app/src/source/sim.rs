//! The simulated camera (`irfront_sim::SimCamera`) as a frame source.

use irfront_core::pipeline::FrameMeta;
use irfront_core::{Image, Rig};
use irfront_sim::{SimCamera, SimOptions};

use super::pace::{Pace, Pacer};
use super::{FrameSource, SourceError};
use crate::RuntimeError;

/// Frames rendered by the simulator, in flight order.
#[derive(Debug)]
pub struct SimSource {
    cam: SimCamera,
    size: (usize, usize),
    n: usize,
    next: usize,
    pacer: Pacer,
    live: bool,
}

impl SimSource {
    /// A simulated flight of `scenario` with `opts`. With `pace = Recorded` the frames
    /// come at their simulated times and the source behaves like a live camera (a full
    /// ring drops the newest frame).
    ///
    /// A live simulated camera reports no per-pixel truth: `opts.truth_samples` is set
    /// to 0 (the simulator would otherwise keep 256 samples per frame for the whole
    /// flight, committed page by page as frames render — a resident set growing ~12 KB
    /// per frame that is the simulator's, not the runtime's; found by the soak test).
    pub fn new(scenario: &str, mut opts: SimOptions, pace: Pace) -> Result<Self, RuntimeError> {
        opts.truth_samples = 0;
        let cam =
            SimCamera::new(scenario, opts).map_err(|e| RuntimeError::Simulator(Box::new(e)))?;
        let c = &cam.rig().camera;
        let size = (c.width, c.height);
        let n = cam.n_frames();
        Ok(Self {
            cam,
            size,
            n,
            next: 0,
            pacer: Pacer::new(pace),
            live: pace == Pace::Recorded,
        })
    }

    /// The scenario's rig.
    pub fn rig(&self) -> &Rig {
        self.cam.rig()
    }

    /// The calibration plates rendered through the same sensor.
    pub fn plates(&mut self) -> Vec<(f64, Vec<Image<u16>>)> {
        self.cam.plates()
    }
}

impl FrameSource for SimSource {
    fn size(&self) -> (usize, usize) {
        self.size
    }

    fn next_frame(&mut self, dst: &mut Image<u16>) -> Result<Option<FrameMeta>, SourceError> {
        if self.next >= self.n {
            return Ok(None);
        }
        let i = self.next;
        self.next += 1;
        let info = self.cam.render_frame(i, dst);
        self.pacer.wait_for(info.t_s);
        Ok(Some(info.meta(i)))
    }

    fn is_live(&self) -> bool {
        self.live
    }
}

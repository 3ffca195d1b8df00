//! The truth-rendering simulator. (Stub: the API the runtime's `sim` source uses.)

use irfront_core::{Image, Rig};

/// Per-frame facts a live simulated camera reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimFrameInfo {
    /// Acquisition time, s.
    pub t_s: f64,
    /// Burst number.
    pub burst: i64,
    /// Freestream temperature, °C.
    pub freestream_c: f64,
}

/// Options of a simulated flight.
#[derive(Debug, Clone, PartialEq)]
pub struct SimOptions {
    /// RNG seed.
    pub seed: u64,
    /// Bursts.
    pub bursts: usize,
    /// Frames per burst.
    pub frames_per_burst: usize,
    /// Sensor size override (square), scaling the intrinsics; `None` keeps the scenario's.
    pub sensor_px: Option<usize>,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            bursts: 3,
            frames_per_burst: 20,
            sensor_px: None,
        }
    }
}

/// A simulated camera: renders raw frames of a scenario on demand.
#[derive(Debug)]
pub struct SimCamera {
    rig: Rig,
    opts: SimOptions,
}

impl SimCamera {
    /// A camera for scenario `name` (`flight`, `tunnel`, `bugstrike`, `weak-heating`, `ts`).
    pub fn new(_name: &str, _opts: SimOptions) -> Result<Self, String> {
        Err("simulator not yet implemented".into())
    }
    /// The scenario's rig.
    pub fn rig(&self) -> &Rig {
        &self.rig
    }
    /// Total frames in the flight.
    pub fn n_frames(&self) -> usize {
        self.opts.bursts * self.opts.frames_per_burst
    }
    /// Calibration plates rendered through the same sensor: (temp °C, frames).
    pub fn plates(&mut self) -> Vec<(f64, Vec<Image<u16>>)> {
        Vec::new()
    }
    /// Renders frame `index` into `dst` (sensor-sized).
    pub fn render_frame(&mut self, index: usize, dst: &mut Image<u16>) -> SimFrameInfo {
        let _ = (index, dst);
        SimFrameInfo {
            t_s: 0.0,
            burst: 0,
            freestream_c: 0.0,
        }
    }
}

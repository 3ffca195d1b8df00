//! The built-in scenarios: a rig (camera, model, fiducials, grid, detection), the
//! nominal camera pose and the physical parameters of the scene.

use irfront_core::Rig;
use irfront_core::rig::{
    CameraSpec, DetectionSpec, FiducialSpec, FiducialsSpec, GridSpec, ModelSpec, Polarity,
    ProcessingSpec, SurfaceSpec,
};
use irfront_core::surface::Surface;
use irfront_core::transform::Pose;
use nalgebra::{Matrix3, Vector3};

use super::SimError;

/// Which built-in scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScenarioKind {
    /// Flight: 50 mm lens, near-normal view, crossflow sawtooth front.
    Flight,
    /// Wind tunnel: 17 mm lens, oblique rolled view, strong distortion, curved surface.
    Tunnel,
    /// Flight with one or two bugstrike turbulent wedges.
    Bugstrike,
    /// Flight with a weak laminar–turbulent difference (~0.4 K) and NETD 60 mK.
    WeakHeating,
    /// Flight geometry with a near-straight Tollmien–Schlichting front.
    Ts,
}

impl ScenarioKind {
    /// Parses a scenario name.
    pub fn from_name(name: &str) -> Result<Self, SimError> {
        Ok(match name {
            "flight" => Self::Flight,
            "tunnel" => Self::Tunnel,
            "bugstrike" => Self::Bugstrike,
            "weak-heating" => Self::WeakHeating,
            "ts" => Self::Ts,
            _ => {
                return Err(SimError::UnknownScenario {
                    name: name.to_owned(),
                });
            }
        })
    }

    /// The scenario's name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Flight => "flight",
            Self::Tunnel => "tunnel",
            Self::Bugstrike => "bugstrike",
            Self::WeakHeating => "weak-heating",
            Self::Ts => "ts",
        }
    }

    /// All scenarios.
    pub const ALL: [Self; 5] = [
        Self::Flight,
        Self::Tunnel,
        Self::Bugstrike,
        Self::WeakHeating,
        Self::Ts,
    ];
}

/// The shape of the transition front.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrontShape {
    /// Crossflow: a jagged sawtooth, teeth pointing upstream along the characteristics.
    Crossflow,
    /// Tollmien–Schlichting: near straight.
    Ts,
}

/// A scenario: the rig at the rendered sensor size plus the scene's physics.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Which one.
    pub kind: ScenarioKind,
    /// The rig (sensor size already scaled).
    pub rig: Rig,
    /// The model surface.
    pub surface: Surface,
    /// Nominal camera pose (model → camera).
    pub nominal: Pose,
    /// Model half-span: the model exists for |z| ≤ this, mm.
    pub half_span_mm: f64,
    /// Base freestream temperature, °C (each burst varies slightly around it).
    pub freestream_c: f64,
    /// Off-model background temperature relative to the freestream, K.
    pub background_dk: f64,
    /// Laminar wall heating above freestream at the nominal front station, K.
    pub heating_k: f64,
    /// Turbulent / laminar heat-transfer ratio at the front.
    pub turb_ratio: f64,
    /// Noise-equivalent temperature difference, K.
    pub netd_k: f64,
    /// Nominal dominant x/c (a 0.001-bin centre: k + 0.5 thousandths).
    pub xc: f64,
    /// Front shape.
    pub front: FrontShape,
    /// Number of bugstrike wedges.
    pub n_wedges: usize,
    /// Crossflow-streak direction, degrees from +X toward +Z.
    pub streak_deg: f64,
    /// Crossflow-streak spanwise wavelength, mm.
    pub streak_lambda_mm: f64,
    /// Crossflow-streak peak relative amplitude of h (just upstream of the front).
    pub streak_amp: f64,
    /// Fiducial emissivity.
    pub fid_emissivity: f64,
    /// Reflected environment temperature seen in the fiducials, °C.
    pub fid_env_c: f64,
    /// Vibration jitter: rotation sigma, degrees (clamped at 2.5 sigma).
    pub jitter_rot_deg: f64,
    /// Vibration jitter: translation sigma, mm (clamped at 2.5 sigma).
    pub jitter_t_mm: f64,
    /// The heated wing's nuisances (heater ripple, spars, overshoot, conduction).
    pub nuisance: Nuisance,
}

/// The physics of a real heated wing that makes the front hard to see, each a knob.
/// [`Nuisance::FLIGHT`] is what the flight scenarios fly with (issue 11's values);
/// [`Nuisance::MILD`] the earlier, gentler wing (kept for the tunnel scenario).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nuisance {
    /// Heater-element ripple: relative amplitude of the heat-flux variation.
    pub ripple_amp: f64,
    /// Heater-element ripple period, mm.
    pub ripple_period_mm: f64,
    /// Direction of the ripple stripes, degrees off the span (0: stripes along z).
    pub ripple_angle_deg: f64,
    /// Structural members under the skin: relative heating drop over a band.
    pub spar_drop: f64,
    /// Width of each structural band (spanwise bands at fixed x/c), mm.
    pub spar_width_mm: f64,
    /// x/c of the bands' centres.
    pub spar_xc: [f64; 2],
    /// Peak turbulent overshoot of h just after the front (relative).
    pub overshoot: f64,
    /// Length over which the overshoot relaxes, mm.
    pub overshoot_mm: f64,
    /// Lateral-conduction blur of the wall temperature (Gaussian σ), mm.
    pub conduction_mm: f64,
}

impl Nuisance {
    /// Issue 11's flight wing: ±4 % ripple, 25 mm period, stripes 30° off the span;
    /// 40 mm bands with 15 % less heating; overshoot relaxing over 30 mm; 0.8 mm
    /// conduction blur.
    pub const FLIGHT: Self = Self {
        ripple_amp: 0.04,
        ripple_period_mm: 25.0,
        ripple_angle_deg: 30.0,
        spar_drop: 0.15,
        spar_width_mm: 40.0,
        spar_xc: [0.22, 0.55],
        overshoot: 0.25,
        overshoot_mm: 30.0,
        conduction_mm: 0.8,
    };
    /// The gentler wing of the first simulator (±1.5 % ripple along the span, 5–6 %
    /// spars, 12 mm overshoot, 1.5 mm conduction).
    pub const MILD: Self = Self {
        ripple_amp: 0.015,
        ripple_period_mm: 25.0,
        ripple_angle_deg: 0.0,
        spar_drop: 0.055,
        spar_width_mm: 60.0,
        spar_xc: [0.12, 0.62],
        overshoot: 0.25,
        overshoot_mm: 12.0,
        conduction_mm: 1.5,
    };
    /// No nuisance at all: uniform heating, no overshoot, no conduction blur beyond
    /// one raster cell.
    pub const NONE: Self = Self {
        ripple_amp: 0.0,
        ripple_period_mm: 25.0,
        ripple_angle_deg: 0.0,
        spar_drop: 0.0,
        spar_width_mm: 40.0,
        spar_xc: [0.22, 0.55],
        overshoot: 0.0,
        overshoot_mm: 30.0,
        conduction_mm: 0.3,
    };
}

/// A camera pose looking from `centre` at `target` with image-up close to model +Z,
/// rolled by `roll_deg` about the optical axis.
pub fn look_at(centre: Vector3<f64>, target: Vector3<f64>, roll_deg: f64) -> Pose {
    let f = (target - centre).normalize();
    let up = Vector3::new(0.0, 0.0, 1.0);
    let down = -(up - f * up.dot(&f)).normalize();
    let right = down.cross(&f);
    let (s, c) = roll_deg.to_radians().sin_cos();
    let x = right * c + down * s;
    let y = -right * s + down * c;
    let r = Matrix3::from_rows(&[x.transpose(), y.transpose(), f.transpose()]);
    Pose::from_rt(&r, -(r * centre))
}

fn square(x: f64, z: f64, surface: &Surface) -> FiducialSpec {
    let s = 51.0;
    let pts = [(x, z), (x + s, z), (x + s, z + s), (x, z + s)];
    FiducialSpec {
        corners_mm: pts.iter().map(|&(x, z)| [x, surface.y(x, z), z]).collect(),
    }
}

fn scale_camera(c: &mut CameraSpec, px: usize) {
    let s = px as f64 / c.width as f64;
    let sy = px as f64 / c.height as f64;
    c.fx *= s;
    c.fy *= sy;
    c.cx = (c.cx + 0.5) * s - 0.5;
    c.cy = (c.cy + 0.5) * sy - 0.5;
    c.width = px;
    c.height = px;
}

impl Scenario {
    /// Builds scenario `kind`, optionally with a smaller square sensor of `sensor_px`.
    pub fn new(kind: ScenarioKind, sensor_px: Option<usize>) -> Result<Self, SimError> {
        let mut sc = match kind {
            ScenarioKind::Tunnel => Self::tunnel(),
            _ => Self::flight_like(kind),
        };
        if let Some(px) = sensor_px {
            if !(32..=8192).contains(&px) {
                return Err(SimError::InvalidOption {
                    name: "sensor",
                    reason: format!("{px} px is outside 32..=8192"),
                });
            }
            scale_camera(&mut sc.rig.camera, px);
        }
        sc.rig.validate()?;
        Ok(sc)
    }

    fn flight_like(kind: ScenarioKind) -> Self {
        let surface = Surface::plane();
        let fiducial = vec![
            square(120.0, 150.0, &surface),
            square(120.0, -201.0, &surface),
            square(1060.0, -25.0, &surface),
        ];
        let rig = Rig {
            camera: CameraSpec {
                width: 1024,
                height: 1024,
                fx: 2800.0,
                fy: 2800.0,
                cx: 511.5,
                cy: 511.5,
                dist: [-0.05, 0.02, 0.0002, -0.0001, 0.0, 0.0, 0.0, 0.0],
            },
            model: ModelSpec {
                chord_mm: 1372.0,
                le_x0_mm: 0.0,
                le_dxdz: 0.0,
                surface: None,
            },
            fiducial,
            fiducials: FiducialsSpec {
                polarity: Polarity::Bright,
            },
            grid: GridSpec {
                x_min_mm: 205.0,
                x_max_mm: 1029.0,
                z_min_mm: -203.0,
                z_max_mm: 203.0,
                pitch_mm: 0.5,
            },
            detection: DetectionSpec {
                angles_deg: if kind == ScenarioKind::Ts {
                    vec![90.0]
                } else {
                    vec![10.0, -10.0]
                },
            },
            processing: ProcessingSpec::default(),
        };
        let target = Vector3::new(615.5, 0.0, 0.0);
        let centre = Vector3::new(700.0, -3050.0, 60.0);
        let (heating_k, netd_k, xc, freestream_c) = match kind {
            ScenarioKind::WeakHeating => (0.65, 0.060, 0.3005, 0.0),
            ScenarioKind::Ts => (3.0, 0.025, 0.4505, 5.0),
            ScenarioKind::Bugstrike => (3.5, 0.025, 0.3505, -5.0),
            _ => (3.5, 0.025, 0.3505, -5.0),
        };
        Self {
            kind,
            rig,
            surface,
            nominal: look_at(centre, target, 1.5),
            half_span_mm: 480.0,
            freestream_c,
            background_dk: -25.0,
            heating_k,
            turb_ratio: 2.5,
            netd_k,
            xc,
            front: if kind == ScenarioKind::Ts {
                FrontShape::Ts
            } else {
                FrontShape::Crossflow
            },
            n_wedges: if kind == ScenarioKind::Bugstrike {
                2
            } else {
                0
            },
            streak_deg: 9.0,
            streak_lambda_mm: 7.0,
            streak_amp: if kind == ScenarioKind::Ts { 0.0 } else { 0.04 },
            fid_emissivity: 0.1,
            fid_env_c: freestream_c + 15.0,
            jitter_rot_deg: 0.08,
            jitter_t_mm: 0.6,
            nuisance: Nuisance::FLIGHT,
        }
    }

    fn tunnel() -> Self {
        let chord = 900.0;
        let xs: Vec<f64> = (0..=9).map(|i| i as f64 * 100.0).collect();
        let zs = vec![-400.0, 0.0, 400.0];
        let bump = |x: f64| -40.0 * (std::f64::consts::PI * x / chord).sin();
        let ys: Vec<Vec<f64>> = [1.0, 0.97, 0.94]
            .iter()
            .map(|k| xs.iter().map(|&x| k * bump(x)).collect())
            .collect();
        let spec = SurfaceSpec {
            x_mm: xs,
            z_mm: zs,
            y_mm: ys,
        };
        let surface = Surface::from_spec(Some(&spec));
        let fiducial = vec![
            square(90.0, 95.0, &surface),
            square(90.0, -146.0, &surface),
            square(670.0, -25.0, &surface),
        ];
        let rig = Rig {
            camera: CameraSpec {
                width: 1024,
                height: 1024,
                fx: 950.0,
                fy: 948.0,
                cx: 515.2,
                cy: 508.7,
                dist: [-0.30, 0.10, 0.0008, -0.0005, -0.01, 0.02, 0.005, 0.001],
            },
            model: ModelSpec {
                chord_mm: chord,
                le_x0_mm: 0.0,
                le_dxdz: -0.05,
                surface: Some(spec),
            },
            fiducial,
            fiducials: FiducialsSpec {
                polarity: Polarity::Dark,
            },
            grid: GridSpec {
                x_min_mm: 150.0,
                x_max_mm: 650.0,
                z_min_mm: -150.0,
                z_max_mm: 150.0,
                pitch_mm: 0.5,
            },
            detection: DetectionSpec::default(),
            processing: ProcessingSpec::default(),
        };
        let target = Vector3::new(405.0, -35.0, 0.0);
        let d = 780.0;
        let a = 45f64.to_radians();
        let centre = target + Vector3::new(0.0, -d * a.cos(), d * a.sin());
        Self {
            kind: ScenarioKind::Tunnel,
            rig,
            surface,
            nominal: look_at(centre, target, 30.0),
            half_span_mm: 350.0,
            freestream_c: 15.0,
            background_dk: -6.0,
            heating_k: 3.0,
            turb_ratio: 2.5,
            netd_k: 0.025,
            xc: 0.4005,
            front: FrontShape::Crossflow,
            n_wedges: 0,
            streak_deg: 9.0,
            streak_lambda_mm: 6.0,
            streak_amp: 0.08,
            fid_emissivity: 0.1,
            fid_env_c: -40.0,
            jitter_rot_deg: 0.05,
            jitter_t_mm: 0.3,
            nuisance: Nuisance::MILD,
        }
    }

    /// Sets the heating so that the front's contrast (laminar minus turbulent wall
    /// temperature either side of the front, median over the span, as the truth reports
    /// it) is `cnr` × NETD. The contrast is linear in the heating.
    pub fn set_cnr(&mut self, cnr: f64, seed: u64) -> Result<(), SimError> {
        if !(cnr.is_finite() && cnr > 0.0 && cnr <= 1000.0) {
            return Err(SimError::InvalidOption {
                name: "cnr",
                reason: format!("{cnr} is outside (0, 1000]"),
            });
        }
        self.heating_k = 1.0;
        let unit = super::scene::BurstScene::new(self, seed, 0).median_contrast_k(&self.rig);
        if !(unit.is_finite() && unit > 0.0) {
            return Err(SimError::InvalidOption {
                name: "cnr",
                reason: "the scenario's front has no contrast".into(),
            });
        }
        self.heating_k = cnr * self.netd_k / unit;
        Ok(())
    }

    /// The reflected environment temperature the fiducials show at freestream `fs_c`, °C.
    pub fn fiducial_env_c(&self, fs_c: f64) -> f64 {
        match self.rig.fiducials.polarity {
            Polarity::Bright => self.fid_env_c.max(fs_c + 10.0),
            Polarity::Dark => self.fid_env_c,
        }
    }

    /// Whether model point (x, z) is on the model (inside its chord and span).
    #[inline]
    pub fn on_model(&self, x: f64, z: f64) -> bool {
        let le = self.rig.le_x(z);
        z.abs() <= self.half_span_mm && x >= le && x <= le + self.rig.model.chord_mm
    }
}

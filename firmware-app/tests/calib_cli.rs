//! `irfront calib intrinsics` through the real binary (FORMAT.md §3): rendered
//! chessboard views as 16-bit PGM in, a `[camera]` table out, the RMS printed.
#![allow(clippy::unwrap_used)]

use irfront_calib::intrinsics::synth::{BoardRender, render_board};
use irfront_core::Image;
use irfront_core::camera::CameraModel;
use irfront_core::rig::CameraSpec;
use irfront_core::transform::Pose;
use nalgebra::{Rotation3, Vector3};

#[test]
fn calib_intrinsics_writes_camera_table_and_prints_rms() {
    let dir = std::env::temp_dir().join(format!("irfront-calib-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cam = CameraModel {
        fx: 610.0,
        fy: 605.0,
        cx: 322.0,
        cy: 250.0,
        dist: [-0.08, 0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        width: 640,
        height: 512,
    };
    let r = BoardRender {
        blur_sigma: 0.8,
        noise_sigma: 0.01,
        ..BoardRender::default()
    };
    let views = [
        (10.0, 20.0, -15.0, [-120.0, -80.0, 560.0]),
        (100.0, -25.0, 20.0, [130.0, -90.0, 580.0]),
        (220.0, 30.0, 25.0, [120.0, 100.0, 600.0]),
        (300.0, -20.0, -30.0, [-130.0, 90.0, 570.0]),
        (45.0, 0.0, 30.0, [0.0, 0.0, 540.0]),
        (160.0, 35.0, 0.0, [0.0, -60.0, 620.0]),
    ];
    let mut args: Vec<String> = vec![
        "calib".into(),
        "intrinsics".into(),
        "--board".into(),
        "9x6".into(),
        "--square-mm".into(),
        "25".into(),
        "--output".into(),
        dir.join("camera.toml").display().to_string(),
    ];
    for (k, &(roll, ax, ay, at)) in views.iter().enumerate() {
        let rot = Rotation3::from_euler_angles(f64::to_radians(ax), f64::to_radians(ay), 0.0)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), f64::to_radians(roll));
        let c = Vector3::new(4.0 * 25.0, 2.5 * 25.0, 0.0);
        let pose = Pose::from_rt(rot.matrix(), Vector3::new(at[0], at[1], at[2]) - rot * c);
        let img = render_board(
            &cam,
            &pose,
            &BoardRender {
                seed: k as u64 + 1,
                ..r
            },
        );
        let px = img
            .as_slice()
            .iter()
            .map(|v| (v * 20000.0 + 10000.0).round() as u16)
            .collect();
        let p = dir.join(format!("view{k}.pgm"));
        irfront_bundle::write_pgm16(&p, &Image::from_vec(640, 512, px).unwrap()).unwrap();
        args.push(p.display().to_string());
    }
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_irfront"))
        .args(&args)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("RMS reprojection error"), "{stdout}");
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Doc {
        camera: CameraSpec,
    }
    let doc: Doc =
        toml::from_str(&std::fs::read_to_string(dir.join("camera.toml")).unwrap()).unwrap();
    let c = doc.camera;
    assert_eq!((c.width, c.height), (640, 512));
    assert!((c.fx / cam.fx - 1.0).abs() < 0.005, "{c:?}");
    assert!((c.cy - cam.cy).abs() < 1.5, "{c:?}");

    // A bad board argument is a one-line error and a non-zero exit.
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_irfront"))
        .args([
            "calib",
            "intrinsics",
            "--board",
            "9by6",
            "--square-mm",
            "25",
            "--output",
            "x.toml",
            "a.pgm",
        ])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert_eq!(
        String::from_utf8_lossy(&bad.stderr).trim().lines().count(),
        1
    );
    let _ = std::fs::remove_dir_all(&dir);
}

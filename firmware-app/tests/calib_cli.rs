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

/// Runs the real binary; returns (success, stdout, stderr).
fn irfront(args: &[String]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_irfront"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn read_toml_camera(p: &std::path::Path) -> CameraSpec {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Doc {
        camera: CameraSpec,
    }
    toml::from_str::<Doc>(&std::fs::read_to_string(p).unwrap())
        .unwrap()
        .camera
}

/// The OpenCV and ROS files as cv2.FileStorage and PyYAML read them
/// (tests/python/camera_files.py).
fn read_back(cv: &std::path::Path, ros: &std::path::Path) -> serde_json::Value {
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/python/camera_files.py");
    let out = std::process::Command::new("python3")
        .arg(script)
        .arg(cv)
        .arg(ros)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "camera_files.py: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

/// Equal to within a few ULPs: the numbers come back through Python's JSON and
/// serde_json, whose default float parser is not correctly rounded (1 ULP).
fn assert_close(a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{a:?} vs {b:?}");
    for (x, y) in a.iter().zip(b) {
        assert!(
            (x - y).abs() <= 4.0 * f64::EPSILON * y.abs(),
            "{a:?} vs {b:?}"
        );
    }
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// The issue-12 interop: on 8 views of the hard simulated IR set, `calib
/// intrinsics --opencv-yaml --ros-yaml --report` writes files that cv2.FileStorage
/// and PyYAML read back to the very numbers of the `[camera]` TOML, residual PNGs of
/// the sensor's size with the residuals drawn, a text report with every σ; `calib
/// convert` round trips toml → opencv → ros → toml exactly; a file that is no
/// camera file is a one-line error.
#[test]
fn interop_files_read_back_in_opencv_and_pyyaml_and_convert_round_trips() {
    use irfront_calib::intrinsics::synth_set::{IrSetConfig, ir_set, write_set};
    let dir = std::env::temp_dir().join(format!("irfront-calib-interop-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = IrSetConfig {
        n_views: 8,
        ..IrSetConfig::default()
    };
    let images = write_set(&ir_set(&cfg), &dir.join("set")).unwrap();
    let p = |n: &str| dir.join(n).display().to_string();
    let mut args: Vec<String> = [
        "calib",
        "intrinsics",
        "--board",
        "9x6",
        "--square-mm",
        "40",
        "--output",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend([
        p("cam.toml"),
        "--opencv-yaml".into(),
        p("cam_cv.yaml"),
        "--ros-yaml".into(),
        p("cam_ros.yaml"),
        "--report".into(),
        p("report"),
    ]);
    args.extend(images.iter().map(|i| i.display().to_string()));
    let (ok, stdout, stderr) = irfront(&args);
    assert!(ok, "{stderr}");
    assert!(
        stdout.contains("RMS reprojection error") && stdout.contains("model "),
        "{stdout}"
    );
    let cam = read_toml_camera(&dir.join("cam.toml"));
    let t = cfg.camera;
    assert!((cam.fx / t.fx - 1.0).abs() < 5e-4, "{cam:?}");
    assert!(
        (cam.cx - t.cx).abs() < 1.0 && (cam.cy - t.cy).abs() < 1.0,
        "{cam:?}"
    );

    // OpenCV and PyYAML read the same numbers back.
    let v = read_back(&dir.join("cam_cv.yaml"), &dir.join("cam_ros.yaml"));
    let k = [cam.fx, 0.0, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0];
    assert_close(&floats(&v["opencv"]["K"]), &k);
    assert_close(&floats(&v["opencv"]["dist"]), &cam.dist);
    assert_eq!(v["opencv"]["dist_shape"], serde_json::json!([1, 8]));
    assert_eq!(v["opencv"]["width"], 640);
    assert_eq!(v["opencv"]["height"], 512);
    let ros = &v["ros"];
    assert_eq!(ros["distortion_model"], "rational_polynomial");
    assert_eq!(
        (ros["width"].as_u64(), ros["height"].as_u64()),
        (Some(640), Some(512))
    );
    assert_close(&floats(&ros["D"]), &cam.dist);
    assert_close(&floats(&ros["K"]), &k);
    assert_eq!(
        floats(&ros["R"]),
        [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    );
    assert_close(
        &floats(&ros["P"]),
        &[
            cam.fx, 0.0, cam.cx, 0.0, 0.0, cam.fy, cam.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
    );

    // The report: every σ, and pictures with the residuals drawn in colour.
    let txt = std::fs::read_to_string(dir.join("report/report.txt")).unwrap();
    for key in [
        "fx ",
        "cy ",
        "k6 ",
        "sigma",
        "view RMS",
        "coverage",
        "magnified",
    ] {
        assert!(txt.contains(key), "{key}: {txt}");
    }
    for name in [
        "residuals_sensor.png",
        "residuals_view_00.png",
        "residuals_view_07.png",
    ] {
        let dec = png::Decoder::new(std::io::BufReader::new(
            std::fs::File::open(dir.join("report").join(name)).unwrap(),
        ));
        let mut rd = dec.read_info().unwrap();
        let mut buf = vec![0u8; rd.output_buffer_size().unwrap()];
        let info = rd.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (640, 512), "{name}");
        let coloured = buf
            .chunks(3)
            .filter(|c| c[0].abs_diff(c[1]) > 60 || c[1].abs_diff(c[2]) > 60)
            .count();
        assert!(coloured > 54, "{name}: {coloured} coloured pixels");
    }

    // convert: toml → opencv → ros → toml gives back the same camera.
    for (to, from, out) in [
        ("opencv", "cam.toml", "c1.yaml"),
        ("ros", "c1.yaml", "c2.yaml"),
        ("toml", "c2.yaml", "c3.toml"),
    ] {
        let (ok, _, stderr) = irfront(&[
            "calib".into(),
            "convert".into(),
            "--to".into(),
            to.into(),
            p(from),
            p(out),
        ]);
        assert!(ok, "{to}: {stderr}");
    }
    assert_eq!(read_toml_camera(&dir.join("c3.toml")), cam);
    let v = read_back(&dir.join("c1.yaml"), &dir.join("c2.yaml"));
    assert_close(&floats(&v["opencv"]["K"]), &k);
    assert_close(&floats(&v["ros"]["D"]), &cam.dist);

    // Not a camera file: one line naming it, non-zero exit.
    std::fs::write(dir.join("junk.yaml"), "hello: world\n").unwrap();
    let (ok, _, stderr) = irfront(&[
        "calib".into(),
        "convert".into(),
        "--to".into(),
        "ros".into(),
        p("junk.yaml"),
        p("x.yaml"),
    ]);
    assert!(!ok);
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("junk.yaml"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

# Sourced (POSIX sh) by tools/scripts/longrun.sh and tests/python/run_aravis_test.sh:
# the rig and source section for Aravis's fake GigE Vision camera (arv-fake-gv-camera),
# whose scene is a test pattern, not a wing: three fiducials and a grid only so that
# the pipeline runs end to end; identity calibration.

# fake_camera_rig W H FX PITCH_MM: rig.toml on stdout, camera W × H (even sizes),
# focal length FX px, grid pitch PITCH_MM.
fake_camera_rig() {
  cat <<TOML
[camera]
width = $1
height = $2
fx = $3
fy = $3
cx = $(( ($1 - 1) / 2 )).5
cy = $(( ($2 - 1) / 2 )).5
[model]
chord_mm = 1000.0
le_x0_mm = 0.0
le_dxdz = 0.0
[[fiducial]]
corners_mm = [[100.0, 0.0, 100.0], [140.0, 0.0, 100.0], [140.0, 0.0, 140.0], [100.0, 0.0, 140.0]]
[[fiducial]]
corners_mm = [[100.0, 0.0, -140.0], [140.0, 0.0, -140.0], [140.0, 0.0, -100.0], [100.0, 0.0, -100.0]]
[[fiducial]]
corners_mm = [[800.0, 0.0, -20.0], [840.0, 0.0, -20.0], [840.0, 0.0, 20.0], [800.0, 0.0, 20.0]]
[grid]
x_min_mm = 200.0
x_max_mm = 600.0
z_min_mm = -100.0
z_max_mm = 100.0
pitch_mm = $4
TOML
}

# fake_camera_source FPS: flight.toml's [source] and [calibration] on stdout.
fake_camera_source() {
  cat <<TOML
[source]
kind = "aravis"
device_id = "Aravis-Fake-GV01"
pixel_format = "mono16"
trigger = "free"
fps = $1
[calibration]
identity = true
TOML
}

cam0:
  camera_model: pinhole
  intrinsics: [902.3, 899.1, 641.2, 358.7]
  distortion_model: radtan
  distortion_coeffs: [-0.05, 0.03, 0.0003, -0.0002]
  resolution: [1280, 720]

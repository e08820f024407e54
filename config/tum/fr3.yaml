%YAML:1.0
# TUM RGB-D freiburg3 sequences (images already undistorted by the publishers).
File.version: "1.0"

Camera.type: "PinHole"
Camera1.fx: 535.4
Camera1.fy: 539.2
Camera1.cx: 320.1
Camera1.cy: 247.6
Camera.width: 640
Camera.height: 480
Camera.fps: 30
Camera.RGB: 1

RGBD.DepthMapFactor: 5000.0
Stereo.ThDepth: 40.0
Stereo.b: 0.0747

ORBextractor.nFeatures: 1000
ORBextractor.scaleFactor: 1.2
ORBextractor.nLevels: 8
ORBextractor.iniThFAST: 20
ORBextractor.minThFAST: 7
Dataset.layout: "tum"
Dataset.maxTimeDifference: 0.02

# --- GaussianMapping (this project) -----------------------------------------------------------
Gaussian.pyramidLevels: 3
Gaussian.lambdaRgb: 0.2
Gaussian.lambdaSemantic: 0.2
Gaussian.useDepth: 1
Gaussian.useSemantic: 0
# The Kinect's auto-exposure changes brightness between frames: one gain and bias per colour
# channel and keyframe (measured on fr1/rpy: +1.2 dB every-5, +0.9 dB non-keyframes; docs/benchmarks.md).
Gaussian.exposure: "channel"
# Seeding that follows the image (docs/benchmarks.md, "Quality against mapping time"): on fr1/rpy at
# ground-truth poses it reaches in 300 s of mapping (20.52 dB) what stride-1 seeding, which
# fills the 2 M budget on Kinect noise, reaches in 600 s.
Gaussian.seedStride: 2
Gaussian.seedDetailStride: 1
Gaussian.seedFlatContrast: 0.03
Gaussian.seedColourError: 0.15

# --- Evaluation (this project) ----------------------------------------------------------------
Eval.maxTimeDifference: 0.02
Eval.protocol: ""  # empty: every-5 and non-keyframes side by side
Eval.alignment: "se3"

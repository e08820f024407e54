%YAML:1.0
# Microsoft 7-Scenes (frame-XXXXXX.color.png, .depth.png in mm, .pose.txt); 30 Hz, no timestamps.
# Colour and depth are not registered to each other in the original release.
File.version: "1.0"

Camera.type: "PinHole"
Camera1.fx: 585.0
Camera1.fy: 585.0
Camera1.cx: 320.0
Camera1.cy: 240.0
Camera.width: 640
Camera.height: 480
Camera.fps: 30
Camera.RGB: 1

RGBD.DepthMapFactor: 1000.0
Stereo.ThDepth: 40.0
Stereo.b: 0.08

ORBextractor.nFeatures: 1000
ORBextractor.scaleFactor: 1.2
ORBextractor.nLevels: 8
ORBextractor.iniThFAST: 20
ORBextractor.minThFAST: 7
Dataset.layout: "7scenes"

# --- GaussianMapping (this project) -----------------------------------------------------------
Gaussian.pyramidLevels: 3
Gaussian.lambdaRgb: 0.2
Gaussian.lambdaSemantic: 0.2
Gaussian.useDepth: 1
Gaussian.useSemantic: 0

# --- Evaluation (this project) ----------------------------------------------------------------
Eval.maxTimeDifference: 0.02
Eval.protocol: ""  # empty: every-5 and non-keyframes side by side
Eval.alignment: "se3"

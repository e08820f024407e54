// Line and point overlays drawn over the splats: trajectories, keyframe frusta, sparse map points.
import { clipFromCamera, multiply, worldFromCamera } from './math3d.js';
import { createProgram } from './gl_util.js';

const VERTEX_SHADER = `#version 300 es
layout(location = 0) in vec3 position;
uniform mat4 clipFromWorld;
void main() {
  gl_Position = clipFromWorld * vec4(position, 1.0);
  gl_PointSize = 3.0;
}`;

const FRAGMENT_SHADER = `#version 300 es
precision mediump float;
uniform vec4 colour;
out vec4 fragColour;
void main() { fragColour = colour; }`;

export const OVERLAYS = {
  trajectory: { label: 'trajectory', colour: [1.0, 0.55, 0.1, 1] },
  groundTruth: { label: 'ground truth', colour: [0.2, 0.85, 0.3, 1] },
  frusta: { label: 'keyframes', colour: [0.3, 0.7, 1.0, 1] },
  points: { label: 'sparse points', colour: [1.0, 1.0, 1.0, 1] },
};

/** Wireframe pyramids (apex at the centre, base `depth` ahead) of the keyframe cameras: GL LINES. */
export function frustumLines(keyframes, camera, depth) {
  const corners = [[0, 0], [camera.width - 1, 0], [camera.width - 1, camera.height - 1], [0, camera.height - 1]]
    .map(([u, v]) => [((u - camera.cx) / camera.fx) * depth, ((v - camera.cy) / camera.fy) * depth, depth]);
  const lines = [];
  for (const { pose } of keyframes) {
    const apex = pose.translation;
    const base = corners.map((c) => worldFromCamera(pose, c));
    base.forEach((corner, i) => lines.push(apex, corner, corner, base[(i + 1) % 4]));
  }
  return new Float32Array(lines.flat());
}

export class OverlayRenderer {
  /**
   * @param {WebGL2RenderingContext} gl
   * @param {{width, height, fx, fy, cx, cy}} frustumCamera intrinsics the frusta are drawn with
   * @param {number} frustumDepth metres
   */
  constructor(gl, scene, frustumCamera, frustumDepth) {
    this.gl = gl;
    this.shader = createProgram(gl, VERTEX_SHADER, FRAGMENT_SHADER, 'overlay');
    const centres = (poses) => new Float32Array(poses.flatMap((p) => p.translation));
    this.layers = {
      trajectory: this.layer(gl.LINE_STRIP, centres(scene.estimated)),
      groundTruth: scene.groundTruth && this.layer(gl.LINE_STRIP, centres(scene.groundTruth)),
      frusta: this.layer(gl.LINES, frustumLines(scene.keyframes, frustumCamera, frustumDepth)),
      points: scene.points && this.layer(gl.POINTS, scene.points),
    };
  }

  layer(mode, vertices) {
    const gl = this.gl;
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    gl.bindBuffer(gl.ARRAY_BUFFER, gl.createBuffer());
    gl.bufferData(gl.ARRAY_BUFFER, vertices, gl.STATIC_DRAW);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 0, 0);
    gl.bindVertexArray(null);
    return { mode, vao, count: vertices.length / 3 };
  }

  /** Names of the overlays this scene has. */
  available() {
    return Object.keys(this.layers).filter((name) => this.layers[name] && this.layers[name].count > 0);
  }

  /** Draws the overlays whose names are in `visible` into the current viewport. */
  draw(camera, visible, near, far) {
    const gl = this.gl;
    const clip = multiply(clipFromCamera(camera.intrinsics, near, far), camera.viewFromWorld);
    gl.useProgram(this.shader.program);
    gl.uniformMatrix4fv(this.shader.uniforms.clipFromWorld, false, clip);
    for (const name of this.available()) {
      if (!visible.has(name)) continue;
      const layer = this.layers[name];
      gl.uniform4fv(this.shader.uniforms.colour, OVERLAYS[name].colour);
      gl.bindVertexArray(layer.vao);
      gl.drawArrays(layer.mode, 0, layer.count);
    }
    gl.bindVertexArray(null);
  }
}

// Draws the Gaussians as instanced screen-space quads, exactly per CONTRACT.md's rendering rule so a
// keyframe view equals the CPU rasteriser: isotropic sigma = f r / z, the 3-sigma and 1/255 cut at
// pixel centres, alpha clamped to 0.99, back to front with premultiplied alpha.
import { createDataTexture, createProgram } from './gl_util.js';
import { FAR, NEAR } from './depth_sort.js';

const TEXTURE_WIDTH = 2048;

const VERTEX_SHADER = `#version 300 es
precision highp float;
precision highp int;
layout(location = 0) in vec2 corner;       // quad corner in [-1, 1]^2
layout(location = 1) in uint splatIndex;   // per instance: the Gaussian, in back-to-front order
uniform highp sampler2D centreRadius;      // RGBA32F: x y z radius
uniform mediump sampler2D colours;         // RGBA8: r g b opacity
uniform mediump sampler2D semantics;       // RGBA8: semantic r g b
uniform bool semantic;
uniform int textureWidth;
uniform mat4 viewFromWorld;
uniform vec4 focalCentre;                  // fx fy cx cy
uniform vec2 viewportSize;
out vec2 pixelOffset;                      // pixel centre minus the Gaussian's centre, in pixels
flat out vec2 sigma;
flat out vec4 colourOpacity;

void main() {
  ivec2 texel = ivec2(int(splatIndex) % textureWidth, int(splatIndex) / textureWidth);
  vec4 gaussian = texelFetch(centreRadius, texel, 0);
  vec4 colour = texelFetch(colours, texel, 0);
  vec3 p = (viewFromWorld * vec4(gaussian.xyz, 1.0)).xyz;
  float opacity = colour.a;
  if (p.z <= ${NEAR} || p.z >= ${FAR.toFixed(1)} || opacity < 1.0 / 255.0) {
    gl_Position = vec4(2.0, 2.0, 2.0, 1.0);  // outside the clip volume: culled
    return;
  }
  vec2 centre = focalCentre.xy * p.xy / p.z + focalCentre.zw;
  sigma = focalCentre.xy * gaussian.w / p.z;
  // Contributes where |d / sigma|^2 <= 2 min(ln(255 o), 4.5): the quad bounds that ellipse (a hair
  // wider, for rounding) and the fragment shader applies the exact test. Fill is the cost here.
  float extent = sqrt(2.0 * min(log(255.0 * opacity), 4.5));
  pixelOffset = corner * (extent * sigma + 0.01);
  vec2 pixel = centre + pixelOffset;
  // Pixel (i, j) from the top-left has its centre at window coordinates (i + 0.5, H - j - 0.5).
  gl_Position = vec4(2.0 * (pixel.x + 0.5) / viewportSize.x - 1.0, 1.0 - 2.0 * (pixel.y + 0.5) / viewportSize.y, 0.0, 1.0);
  colourOpacity = vec4(semantic ? texelFetch(semantics, texel, 0).rgb : colour.rgb, opacity);
}`;

const FRAGMENT_SHADER = `#version 300 es
precision highp float;
in vec2 pixelOffset;
flat in vec2 sigma;
flat in vec4 colourOpacity;
out vec4 fragColour;

void main() {
  vec2 d = pixelOffset / sigma;
  float logOpacity = log(colourOpacity.a);
  float power = logOpacity - 0.5 * dot(d, d);
  if (power < max(log(1.0 / 255.0), logOpacity - 4.5)) discard;
  float alpha = min(0.99, exp(power));
  fragColour = vec4(colourOpacity.rgb * alpha, alpha);
}`;

export class SplatRenderer {
  /** @param {WebGL2RenderingContext} gl */
  constructor(gl, scene) {
    this.gl = gl;
    this.background = scene.background;
    this.hasSemantic = Boolean(scene.semantic);
    this.shader = createProgram(gl, VERTEX_SHADER, FRAGMENT_SHADER, 'splat');
    const texture = (internalFormat, format, type, data) =>
      createDataTexture(gl, { internalFormat, format, type, width: TEXTURE_WIDTH, elements: scene.count, data });
    this.centreRadius = texture(gl.RGBA32F, gl.RGBA, gl.FLOAT, scene.centreRadius);
    this.colours = texture(gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, scene.colour);
    this.semantics = this.hasSemantic ? texture(gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, scene.semantic) : this.colours;
    this.corners = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, this.corners);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 1, -1, -1, 1, 1, 1]), gl.STATIC_DRAW);
  }

  /** A draw order: its own instance buffer, so the main view and keyframe renders don't share one. */
  createOrder() {
    const gl = this.gl;
    const vao = gl.createVertexArray();
    const indices = gl.createBuffer();
    gl.bindVertexArray(vao);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.corners);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 2, gl.FLOAT, false, 0, 0);
    gl.bindBuffer(gl.ARRAY_BUFFER, indices);
    gl.enableVertexAttribArray(1);
    gl.vertexAttribIPointer(1, 1, gl.UNSIGNED_INT, 0, 0);
    gl.vertexAttribDivisor(1, 1);
    gl.bindVertexArray(null);
    return {
      count: 0,
      upload(order) {
        gl.bindBuffer(gl.ARRAY_BUFFER, indices);
        gl.bufferData(gl.ARRAY_BUFFER, order, gl.DYNAMIC_DRAW);
        this.count = order.length;
      },
      vao,
    };
  }

  /**
   * Clears the viewport to the background and draws `order` into the bound framebuffer, whose
   * viewport and scissor the caller has set to `camera.intrinsics`' size.
   * @param {{viewFromWorld: Float32Array, intrinsics: {width, height, fx, fy, cx, cy}}} camera
   */
  draw(order, camera, semantic) {
    const gl = this.gl;
    const { uniforms } = this.shader;
    const background = semantic ? [0, 0, 0] : this.background;
    gl.enable(gl.SCISSOR_TEST);
    gl.clearColor(background[0], background[1], background[2], 1);
    gl.clear(gl.COLOR_BUFFER_BIT);
    gl.disable(gl.DEPTH_TEST);
    gl.enable(gl.BLEND);
    gl.blendFunc(gl.ONE, gl.ONE_MINUS_SRC_ALPHA);
    gl.useProgram(this.shader.program);
    [this.centreRadius, this.colours, this.semantics].forEach((texture, unit) => {
      gl.activeTexture(gl.TEXTURE0 + unit);
      gl.bindTexture(gl.TEXTURE_2D, texture);
    });
    gl.uniform1i(uniforms.centreRadius, 0);
    gl.uniform1i(uniforms.colours, 1);
    gl.uniform1i(uniforms.semantics, 2);
    gl.uniform1i(uniforms.semantic, semantic && this.hasSemantic ? 1 : 0);
    gl.uniform1i(uniforms.textureWidth, TEXTURE_WIDTH);
    gl.uniformMatrix4fv(uniforms.viewFromWorld, false, camera.viewFromWorld);
    const { fx, fy, cx, cy, width, height } = camera.intrinsics;
    gl.uniform4f(uniforms.focalCentre, fx, fy, cx, cy);
    gl.uniform2f(uniforms.viewportSize, width, height);
    gl.bindVertexArray(order.vao);
    gl.drawArraysInstanced(gl.TRIANGLE_STRIP, 0, 4, order.count);
    gl.bindVertexArray(null);
    gl.disable(gl.BLEND);
  }
}

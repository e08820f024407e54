// WebGL2 helpers: programs with readable errors, data textures.

export function createProgram(gl, vertexSource, fragmentSource, name) {
  const compile = (type, source) => {
    const shader = gl.createShader(type);
    gl.shaderSource(shader, source);
    gl.compileShader(shader);
    if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) {
      const stage = type === gl.VERTEX_SHADER ? 'vertex' : 'fragment';
      throw new Error(`${name} ${stage} shader: ${gl.getShaderInfoLog(shader)}`);
    }
    return shader;
  };
  const program = gl.createProgram();
  gl.attachShader(program, compile(gl.VERTEX_SHADER, vertexSource));
  gl.attachShader(program, compile(gl.FRAGMENT_SHADER, fragmentSource));
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(`${name} program: ${gl.getProgramInfoLog(program)}`);
  const uniforms = {};
  const uniformCount = gl.getProgramParameter(program, gl.ACTIVE_UNIFORMS);
  for (let i = 0; i < uniformCount; i++) {
    const { name: uniform } = gl.getActiveUniform(program, i);
    uniforms[uniform] = gl.getUniformLocation(program, uniform);
  }
  return { program, uniforms };
}

/**
 * A texture holding `elements` texels of per-element data, `width` texels per row (shaders address
 * element i at (i % width, i / width) with texelFetch). The data is padded to whole rows.
 */
export function createDataTexture(gl, { internalFormat, format, type, width, elements, data }) {
  const height = Math.max(1, Math.ceil(elements / width));
  if (height > gl.getParameter(gl.MAX_TEXTURE_SIZE)) {
    throw new Error(`${elements} Gaussians need a ${width} x ${height} texture, larger than this GPU's ${gl.getParameter(gl.MAX_TEXTURE_SIZE)}`);
  }
  const padded = new data.constructor(width * height * 4);
  padded.set(data);
  const texture = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, texture);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  gl.texImage2D(gl.TEXTURE_2D, 0, internalFormat, width, height, 0, format, type, padded);
  return texture;
}

/** Viewport and scissor to `rect` given top-down (as CSS is), for a target of `targetHeight` rows. */
export function setViewport(gl, rect, targetHeight) {
  const y = targetHeight - rect.y - rect.height;
  gl.viewport(rect.x, y, rect.width, rect.height);
  gl.scissor(rect.x, y, rect.width, rect.height);
}

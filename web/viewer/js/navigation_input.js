// Mouse and keyboard bindings of a Navigation. Orbit: left drag turns about the target, wheel zooms,
// right or shift drag pans. Fly: left drag looks around, WASD moves, Q/E go down/up, wheel dollies.

const RADIANS_PER_PIXEL = 0.005;
const FLY_KEYS = { KeyW: [1, 0, 0], KeyS: [-1, 0, 0], KeyD: [0, 1, 0], KeyA: [0, -1, 0], KeyE: [0, 0, 1], KeyQ: [0, 0, -1] };

export class NavigationInput {
  /**
   * @param {HTMLCanvasElement} canvas
   * @param {import('./navigation.js').Navigation} navigation
   * @param {{mode: () => 'orbit'|'fly', focalPixels: () => number, speed: () => number, onMove: () => void}} options
   *   focalPixels: the view's fy in CSS pixels (pan follows the cursor); speed: fly speed, metres per second
   */
  constructor(canvas, navigation, options) {
    this.navigation = navigation;
    this.options = options;
    this.keys = new Set();
    let last = null;
    canvas.addEventListener('contextmenu', (event) => event.preventDefault());
    canvas.addEventListener('pointerdown', (event) => {
      canvas.setPointerCapture(event.pointerId);
      last = { x: event.clientX, y: event.clientY, pan: event.button === 2 || event.shiftKey };
    });
    canvas.addEventListener('pointermove', (event) => {
      if (!last) return;
      const dx = event.clientX - last.x;
      const dy = event.clientY - last.y;
      last.x = event.clientX;
      last.y = event.clientY;
      this.drag(dx, dy, last.pan);
    });
    const release = () => { last = null; };
    canvas.addEventListener('pointerup', release);
    canvas.addEventListener('pointercancel', release);
    canvas.addEventListener('wheel', (event) => {
      event.preventDefault();
      const steps = event.deltaY / 100;
      if (this.options.mode() === 'orbit') navigation.zoom(Math.exp(0.15 * steps));
      else navigation.move(-0.1 * steps * this.options.speed(), 0, 0);
      this.options.onMove();
    }, { passive: false });
    canvas.tabIndex = 0; // keyboard focus for fly keys
    canvas.addEventListener('keydown', (event) => {
      if (!(event.code in FLY_KEYS)) return;
      this.keys.add(event.code);
      this.options.onMove();
    });
    canvas.addEventListener('keyup', (event) => this.keys.delete(event.code));
    canvas.addEventListener('blur', () => this.keys.clear());
  }

  drag(dx, dy, pan) {
    const nav = this.navigation;
    if (pan) {
      const f = this.options.focalPixels();
      nav.pan(dx / f, dy / f);
    } else if (this.options.mode() === 'orbit') {
      nav.orbit(-dx * RADIANS_PER_PIXEL, -dy * RADIANS_PER_PIXEL);
    } else {
      nav.look(-dx * RADIANS_PER_PIXEL, -dy * RADIANS_PER_PIXEL);
    }
    this.options.onMove();
  }

  /** Applies the held fly keys for `seconds`; true while any is held (the caller keeps animating). */
  update(seconds) {
    if (this.keys.size === 0 || this.options.mode() !== 'fly') return false;
    const step = this.options.speed() * seconds;
    const total = [0, 0, 0];
    for (const code of this.keys) FLY_KEYS[code].forEach((v, i) => { total[i] += v * step; });
    this.navigation.move(...total);
    return true;
  }
}

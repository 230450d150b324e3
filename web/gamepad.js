// rownav gamepad (the Gamepad API, "standard" mapping): what people in a field hold.
//   LB (button 4) held: the dead-man; with it, the left stick drives (up: forward, left: turn
//                       left); letting go of it stops the robot
//   A  (button 0):      take over, or release
//   B  (button 1):      emergency stop
// The page shows the pad it found. Plain ES module, no build step.
const $ = (id) => document.getElementById(id);
export const BUTTONS = { deadman: 4, toggle: 0, estop: 1 };
const DEAD_ZONE = 0.12;

export const pad = { connected: null, driving: false, pressed: {} };
let controls = null;

function edge(gp, name) {
  // true once per press
  const down = !!(gp.buttons[BUTTONS[name]] && gp.buttons[BUTTONS[name]].pressed);
  const was = !!pad.pressed[name];
  pad.pressed[name] = down;
  return down && !was;
}

function axis(v) { return Math.abs(v) < DEAD_ZONE ? 0 : v; }

function poll() {
  const pads = navigator.getGamepads ? Array.from(navigator.getGamepads()).filter(Boolean) : [];
  const gp = pads[0] || null;
  const name = gp ? gp.id : null;
  if (name !== pad.connected) {
    pad.connected = name;
    $("gamepad").hidden = !name;
    $("gamepad").textContent = name ? `🎮 ${name.slice(0, 40)}` : "";
  }
  if (gp) {
    if (edge(gp, "estop")) controls.api("/api/estop");
    if (edge(gp, "toggle")) controls.toggleTakeover();
    const held = !!(gp.buttons[BUTTONS.deadman] && gp.buttons[BUTTONS.deadman].pressed);
    if (held) {
      controls.setTeleop(-axis(gp.axes[1] || 0) * 0.5, -axis(gp.axes[0] || 0) * 1.0);
      if (!pad.driving) { pad.driving = true; controls.beginTeleop(); }
    } else if (pad.driving) {
      pad.driving = false; controls.stopTeleop();
    }
  } else if (pad.driving) {
    pad.driving = false; controls.stopTeleop();  // the pad went away: the dead-man lets go
  }
  requestAnimationFrame(poll);
}

export function initGamepad(c) {
  controls = c;
  window.addEventListener("gamepadconnected", () => {});  // some browsers list pads only after this event has a listener
  requestAnimationFrame(poll);
}

// The one module of third-party code the viewer loads: three.js and the orbit camera control.
export * from "three";
export { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";

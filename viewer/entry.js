// The three.js pieces robline's viewer uses, bundled into one script that defines the
// global `RoblineThree` (robline/view/vendor/three.min.js). Rebuild with viewer/build.sh.
export * from "three";
export { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";

// viewer.js - the footfall preview page: a walk over its terrain, in three.js.
//
// `footfall preview` inlines this module into the page (clients/cli/preview_page.c)
// beside the data it reads: the walk's JSON (#ff-walk, docs/walk-format.md), the
// page's facts (#ff-meta) and the terrain samples shown, as base64 float32
// positions (#ff-positions) and RGB bytes (#ff-colours). three.js comes from the
// page's import map. Nothing is fetched.
//
// The feet and the body move linearly between their keys (positions and Euler
// angles alike): at a key's frame a node is exactly at that key. That is a
// preview's choice, not the walk's: animation packages interpolate as they like.
//
// For tests and scripts, window.footfall is a small read-only hook:
//   frameRange          [start_frame, end_frame]
//   setFrame(f)         pause and show frame f (clamped to the range); returns it
//   frame()             the frame shown
//   playing()           whether it plays
//   footPositions()     {foot name: [x, y, z]} as drawn
//   bodyPosition()      [x, y, z] as drawn
//   samples             {shown, total}: terrain samples drawn, and in the file
//   framesRendered()    frames drawn so far (the page draws only when something
//                       changed: playing, the scrubber, the camera, the size)
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

const walk = JSON.parse(document.getElementById("ff-walk").textContent);
const meta = JSON.parse(document.getElementById("ff-meta").textContent);

function decodeBase64(id) {
    const text = document.getElementById(id).textContent.trim();
    const binary = atob(text);
    const bytes = new Uint8Array(binary.length);
    for (let i = 0; i < binary.length; i++)
        bytes[i] = binary.charCodeAt(i);
    return bytes;
}

// A track's key at frame: the key itself at a key's frame, the first before the
// first key, the last after the last, and linear between two keys.
function sampleTrack(keys, frame) {
    if (frame <= keys[0].frame)
        return { pos: keys[0].pos, rot: keys[0].rot };
    const last = keys[keys.length - 1];
    if (frame >= last.frame)
        return { pos: last.pos, rot: last.rot };
    let lo = 0, hi = keys.length - 1; // keys[lo].frame <= frame < keys[hi].frame
    while (hi - lo > 1) {
        const m = (lo + hi) >> 1;
        if (keys[m].frame <= frame)
            lo = m;
        else
            hi = m;
    }
    const a = keys[lo], b = keys[hi];
    if (a.frame === frame)
        return { pos: a.pos, rot: a.rot };
    const t = (frame - a.frame) / (b.frame - a.frame);
    const mix = (u, v) => u.map((x, i) => x + (v[i] - x) * t);
    return { pos: mix(a.pos, b.pos), rot: mix(a.rot, b.rot) };
}

// The walk's rotations are Euler xyz in degrees with R = Rz Ry Rx, which is
// three.js's order "ZYX".
function setPose(object, key) {
    object.position.set(key.pos[0], key.pos[1], key.pos[2]);
    const r = THREE.MathUtils.degToRad;
    object.rotation.set(r(key.rot[0]), r(key.rot[1]), r(key.rot[2]), "ZYX");
}

// The swing's curve: the parabola through lift (t = 0), mid (1/2), land (1).
function swingPoint(step, t) {
    const a = 2 * t * t - 3 * t + 1, b = -4 * t * t + 4 * t, c = 2 * t * t - t;
    return new THREE.Vector3(
        a * step.start[0] + b * step.mid[0] + c * step.end[0],
        a * step.start[1] + b * step.mid[1] + c * step.end[1],
        a * step.start[2] + b * step.mid[2] + c * step.end[2]);
}

function footColour(i, count) {
    return new THREE.Color().setHSL((i / Math.max(count, 1) + 0.02) % 1, 0.85, 0.58);
}

// The walk's extent and a length to size markers by: the median step, or a
// hundredth of the extent for a walk that never stepped.
function walkScale() {
    const box = new THREE.Box3();
    for (const track of [...walk.feet, walk.body])
        for (const key of track.keys)
            box.expandByPoint(new THREE.Vector3(...key.pos));
    const diagonal = Math.max(box.getSize(new THREE.Vector3()).length(), 1e-3);
    const lengths = walk.steps.map(s => new THREE.Vector3(...s.start).distanceTo(new THREE.Vector3(...s.end)))
        .filter(l => l > 0).sort((x, y) => x - y);
    const step = lengths.length ? lengths[lengths.length >> 1] : diagonal / 100;
    return { box, diagonal, step };
}

const FOV = 50; // the camera's vertical field of view, degrees
const SRGB_TO_LINEAR = Float32Array.from({ length: 256 }, (_, byte) => {
    const c = byte / 255;
    return c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4);
});

function buildTerrain(scene) {
    const positions = decodeBase64("ff-positions");
    const colours = decodeBase64("ff-colours");
    const shown = meta.samples_shown;
    if (positions.length !== shown * 12 || colours.length !== shown * 3)
        throw new Error(`the page's samples are truncated: ${positions.length} position bytes and ${colours.length} colour bytes for ${shown} samples`);
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(positions.buffer), 3));
    // The page carries sRGB bytes (the ramps as published); three.js works in
    // linear light and takes vertex colours as linear, so they are converted
    // once here, or every sample shows too bright (viridis' dark purple as mauve).
    const linear = new Float32Array(colours.length);
    for (let i = 0; i < colours.length; i++)
        linear[i] = SRGB_TO_LINEAR[colours[i]];
    geometry.setAttribute("color", new THREE.BufferAttribute(linear, 3));
    geometry.computeBoundingBox();
    // a point a little wider than the spacing of the samples shown over the
    // terrain's two largest extents, so they close into a surface. three.js
    // draws an attenuated point `size` pixels wide at (viewport height / 2)
    // units away, which is tan (fov / 2) times narrower than a world length.
    const size = geometry.boundingBox.getSize(new THREE.Vector3()).toArray().sort((x, y) => y - x);
    const area = Math.max(size[0] * Math.max(size[1], size[0] * 0.01), 1e-6);
    const spacing = Math.sqrt(area / Math.max(shown, 1));
    const width = spacing * 1.3 / Math.tan(THREE.MathUtils.degToRad(FOV / 2));
    const material = new THREE.PointsMaterial({ size: width, vertexColors: true, sizeAttenuation: true });
    scene.add(new THREE.Points(geometry, material));
    return spacing;
}

function buildSteps(scene, colours, scale, spacing) {
    const radius = scale.step * 0.1;
    const disc = new THREE.CircleGeometry(radius, 20);
    const up = new THREE.Vector3(0, 0, 1); // the disc's own normal
    walk.feet.forEach((foot, f) => {
        const steps = walk.steps.filter(s => s.foot === foot.name);
        if (!steps.length)
            return;
        const markers = new THREE.InstancedMesh(disc,
            new THREE.MeshBasicMaterial({ color: colours[f], side: THREE.DoubleSide, transparent: true, opacity: 0.8 }),
            steps.length);
        const matrix = new THREE.Matrix4();
        const arc = [];
        steps.forEach((step, i) => {
            const normal = new THREE.Vector3(...step.normal_end).normalize();
            const turn = new THREE.Quaternion().setFromUnitVectors(up, normal);
            // lifted off the surface by about a sample's spacing: the points
            // are squares facing the camera, and would hide it
            const at = new THREE.Vector3(...step.end).addScaledVector(normal, Math.min(spacing * 0.7, radius));
            markers.setMatrixAt(i, matrix.compose(at, turn, new THREE.Vector3(1, 1, 1)));
            const segments = 16;
            for (let k = 0; k < segments; k++)
                arc.push(swingPoint(step, k / segments), swingPoint(step, (k + 1) / segments));
        });
        scene.add(markers);
        const lines = new THREE.BufferGeometry().setFromPoints(arc);
        scene.add(new THREE.LineSegments(lines, new THREE.LineBasicMaterial({ color: colours[f] })));
    });
}

function buildRig(scene, colours, scale) {
    const s = scale.step;
    const feet = walk.feet.map((foot, f) => {
        const mesh = new THREE.Mesh(new THREE.BoxGeometry(s * 0.12, s * 0.05, s * 0.22),
            new THREE.MeshStandardMaterial({ color: colours[f], roughness: 0.6 }));
        mesh.name = foot.name;
        scene.add(mesh);
        return mesh;
    });
    const body = new THREE.Mesh(new THREE.BoxGeometry(s * 0.25, s * 0.12, s * 0.3),
        new THREE.MeshStandardMaterial({ color: 0xdddddd, roughness: 0.5 }));
    body.name = walk.body.name;
    scene.add(body);
    // a line from the body to each foot, moved every frame
    const legs = new THREE.BufferGeometry();
    legs.setAttribute("position", new THREE.BufferAttribute(new Float32Array(walk.feet.length * 6), 3));
    scene.add(new THREE.LineSegments(legs, new THREE.LineBasicMaterial({ color: 0x9aa0aa })));
    return { feet, body, legs };
}

function fillLegend(colours) {
    const legend = document.getElementById("legend");
    walk.feet.forEach((foot, f) => {
        const item = document.createElement("li");
        const swatch = document.createElement("span");
        swatch.style.background = "#" + colours[f].getHexString();
        item.append(swatch, foot.name);
        legend.append(item);
    });
}

function formatFrame(frame) {
    return Number.isInteger(frame) ? String(frame) : frame.toFixed(2);
}

function start() {
    const canvas = document.getElementById("view");
    const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio);
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0x15171c);
    scene.add(new THREE.HemisphereLight(0xffffff, 0x334455, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.5);
    sun.position.set(1, 2, 1.5);
    scene.add(sun);

    const scale = walkScale();
    const spacing = buildTerrain(scene);
    const colours = walk.feet.map((_, f) => footColour(f, walk.feet.length));
    buildSteps(scene, colours, scale, spacing);
    const rig = buildRig(scene, colours, scale);
    fillLegend(colours);

    // frame the walk: from behind its start, above, looking at its middle
    const camera = new THREE.PerspectiveCamera(FOV, 1, scale.diagonal / 1000, scale.diagonal * 100);
    const centre = scale.box.getCenter(new THREE.Vector3());
    const distance = Math.max(scale.diagonal, scale.step * 4) * 0.9;
    camera.position.copy(centre).add(new THREE.Vector3(0.9, 0.7, -0.8).normalize().multiplyScalar(distance));
    const controls = new OrbitControls(camera, canvas);
    controls.target.copy(centre);
    controls.update();
    controls.addEventListener("change", () => { state.dirty = true; });

    const first = walk.start_frame, last = walk.end_frame;
    const scrubber = document.getElementById("scrubber");
    const shownFrame = document.getElementById("frame");
    const play = document.getElementById("play");
    const speed = document.getElementById("speed");
    scrubber.min = String(first);
    scrubber.max = String(last);
    // drawn only when something changed: a paused page costs nothing
    const state = { frame: first, playing: false, rendered: 0, dirty: true, clock: performance.now() };

    function show(frame) {
        state.frame = Math.min(Math.max(frame, first), last);
        const legs = rig.legs.attributes.position;
        const body = sampleTrack(walk.body.keys, state.frame);
        setPose(rig.body, body);
        walk.feet.forEach((foot, f) => {
            const key = sampleTrack(foot.keys, state.frame);
            setPose(rig.feet[f], key);
            legs.setXYZ(2 * f, body.pos[0], body.pos[1], body.pos[2]);
            legs.setXYZ(2 * f + 1, key.pos[0], key.pos[1], key.pos[2]);
        });
        legs.needsUpdate = true;
        scrubber.value = String(state.frame);
        shownFrame.value = formatFrame(state.frame);
        state.dirty = true;
    }
    function setPlaying(on) {
        state.playing = on;
        state.clock = performance.now();
        play.textContent = on ? "Pause" : "Play";
    }

    play.addEventListener("click", () => setPlaying(!state.playing));
    scrubber.addEventListener("input", () => {
        setPlaying(false);
        show(Number(scrubber.value));
    });

    function resize() {
        const width = canvas.clientWidth, height = canvas.clientHeight;
        if (canvas.width !== Math.floor(width * renderer.getPixelRatio()) || camera.aspect !== width / height) {
            renderer.setSize(width, height, false);
            camera.aspect = width / Math.max(height, 1);
            camera.updateProjectionMatrix();
            state.dirty = true;
        }
    }
    function tick(now) {
        if (state.playing && last > first) {
            const elapsed = Math.min((now - state.clock) / 1000, 0.25); // a hidden tab does not jump
            let next = state.frame + elapsed * walk.fps * Number(speed.value);
            if (next > last)
                next = first + (next - last) % (last - first);
            show(next);
        }
        state.clock = now;
        resize();
        if (state.dirty) {
            renderer.render(scene, camera);
            state.rendered++;
            state.dirty = false;
        }
        requestAnimationFrame(tick);
    }
    show(first);
    // a walk of no steps is one pose: nothing to play
    setPlaying(last > first);
    play.disabled = !(last > first);

    window.footfall = Object.freeze({
        frameRange: Object.freeze([first, last]),
        samples: Object.freeze({ shown: meta.samples_shown, total: meta.samples_total }),
        setFrame(frame) {
            setPlaying(false);
            show(Number(frame));
            return state.frame;
        },
        frame: () => state.frame,
        playing: () => state.playing,
        footPositions: () => Object.fromEntries(walk.feet.map((foot, f) => [foot.name, rig.feet[f].position.toArray()])),
        bodyPosition: () => rig.body.position.toArray(),
        framesRendered: () => state.rendered,
    });
    requestAnimationFrame(tick);
}

try {
    start();
} catch (error) {
    const shown = document.getElementById("error");
    shown.hidden = false;
    shown.textContent = "The preview could not be drawn: " + error.message;
    throw error;
}

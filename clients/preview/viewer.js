// viewer.js - the footfall preview page: a walk over its terrain, in three.js.
//
// `footfall preview` inlines this module into the page (clients/cli/preview_page.c)
// beside the data it reads: the walk's JSON (#ff-walk, docs/walk-format.md), the
// page's facts (#ff-meta) and the terrain samples shown, as base64 float32
// positions (#ff-positions) and RGB bytes (#ff-colours). three.js comes from the
// page's import map. Nothing is fetched.
//
// The feet and the body move linearly between their keys (positions and Euler
// angles alike): at a key's frame a node is exactly at that key. A natural walk
// ("style": "natural") is made to be played so, in every format; a thesis walk
// leaves interpolation to the animation package.
//
// The feet are drawn as their soles when the page's facts carry the rig
// (#ff-meta's "rig": its forward, up and sole, from `footfall preview --rig` or
// the template a natural walk's "rig" names): a box heel to toe, the sole's
// width, posed by the foot's key as it plays; the landings as the soles where
// each foot stands flat after landing. A natural walk's swing arcs are its
// feet's played paths (the keys between lift and landing), a thesis walk's the
// parabola through each step's start, mid and end. Without the rig the feet are
// boxes and the landings discs.
//
// With the rig the page also knows its legs (#ff-meta's "legs": the body's
// pivot, each foot's hip and leg length): each leg is drawn as two sticks, hip
// to knee to the foot's key point, the hip carried by the body (its played
// position plus its rotation of the hip's offset from the pivot), the knee
// from a two-bone solve (thigh and shin each half the leg's length) bent
// towards the body's forward; a foot farther from its hip than the leg is
// long is reached for by a straight leg, drawn red. The body is then its frame:
// the hips joined across and each hip to the pivot. The "legs" check box shows
// them, or (off) the body's box and a line from it to each foot, as the page
// draws them without the rig. A foot whose knee has a pole target in the walk
// (a "knee" node) bends its knee towards that target instead, as a DCC's IK
// does.
//
// A natural walk's upper body ("nodes": pelvis, chest, head, shoulders, tail,
// arms, knee pole targets, each a track like the body's) is drawn as sticks:
// the spine from the body's pivot through the pelvis, chest (shoulders) and
// head (a multiped's pelvis and tail behind the pivot, its chest, shoulders and
// head in front), each arm a stick from its node hanging along the node's down
// (its rotation of the rest up, negated) ARM_FRACTION of the mean leg long, the
// head a ball with a line along its forward, and each knee pole target a small
// cross with a faint line to the knee the legs are drawn with. The "upper body"
// check box shows them; a walk without nodes has neither them nor the box.
//
// For tests and scripts, window.footfall is a small read-only hook:
//   frameRange          [start_frame, end_frame]
//   setFrame(f)         pause and show frame f (clamped to the range); returns it
//   frame()             the frame shown
//   playing()           whether it plays
//   footPositions()     {foot name: [x, y, z]} as drawn
//   bodyPosition()      [x, y, z] as drawn
//   footSoles()         {foot name: {heel, toe, width, up}} of the drawn soles
//                       (null without the rig): the drawn box's heel and toe
//                       ends on its bottom's middle line, its width, the foot's up
//   swingArcs()         [{foot, points: [[x, y, z], ...]}] per step, as drawn
//   landingSoles()      [{foot, corners: [4 x [x, y, z]]}] per step, as drawn
//                       (null without the rig), raised landingLift along the
//                       foot's up off its key
//   landingLift         how far the landing soles are raised
//   legs()              {shown, feet: {foot name: {hip, knee, foot, colour,
//                       overreach}}, frame: [[a, b], ...]} as drawn (null
//                       without the rig): each leg's joints, its colour and
//                       whether it is drawn as overreaching; the body frame's
//                       segments
//   legColours          {reach, overreach}: a leg's colour in reach, beyond it
//   footColours         each foot's colour ("#rrggbb"), in the walk's foot order:
//                       the SVG's
//   upperBody()         {shown, nodes: {name: {role, pos}}, spine: [[a, b], ...],
//                       arms: {name: {root, hand}}, head: {pos, look} | null,
//                       knees: {name: {foot, target, cross, knee}}, armLength,
//                       lookLength} as drawn (null without nodes): each node's
//                       drawn point, the spine's segments, each arm's ends, the
//                       head and the end of its forward line, each knee target,
//                       its cross's three segments and the knee its faint line
//                       runs to (null when no legs are drawn)
//   upperColours        {spine, pole}: the spine's, arms' and head's colour; the
//                       knee targets'
//   samples             {shown, total}: terrain samples drawn, and in the file
//   framesRendered()    frames drawn so far (the page draws only when something
//                       changed: playing, the scrubber, the camera, the size)
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

const walk = JSON.parse(document.getElementById("ff-walk").textContent);
const meta = JSON.parse(document.getElementById("ff-meta").textContent);
const rigFacts = meta.rig ?? null; // forward, up and sole; null: not known
const legFacts = (rigFacts && meta.legs) ?? null; // pivot, hips, leg lengths; null: not known
const nodeTracks = walk.nodes ?? []; // the upper body's nodes, in the walk's order
const natural = walk.style === "natural";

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

// The rig's rest frame as the engine makes it (ff_frame_make): up, forward made
// square to it, side = up x forward; `matrix` takes the rest axes (side, up,
// forward as x, y, z) to the rig's.
function restBasis(rig) {
    const up = new THREE.Vector3(...rig.up).normalize();
    const forward = new THREE.Vector3(...rig.forward);
    forward.addScaledVector(up, -forward.dot(up)).normalize();
    const side = new THREE.Vector3().crossVectors(up, forward);
    return { side, up, forward, matrix: new THREE.Matrix4().makeBasis(side, up, forward) };
}

// Two keys that are the same pose: a planted hold.
function samePose(a, b) {
    return a.pos.every((v, i) => v === b.pos[i]) && a.rot.every((v, i) => v === b.rot[i]);
}

// The foot's pose standing flat after it lands at `frame`: the first planted
// hold at or after it, else the pose played at the frame.
function flatAfter(keys, frame) {
    for (let k = 0; k + 1 < keys.length; k++)
        if (keys[k].frame >= frame && samePose(keys[k], keys[k + 1]))
            return keys[k];
    return sampleTrack(keys, frame);
}

// A key's rotation as a three.js quaternion.
function keyQuaternion(key) {
    const r = THREE.MathUtils.degToRad;
    return new THREE.Quaternion().setFromEuler(new THREE.Euler(r(key.rot[0]), r(key.rot[1]), r(key.rot[2]), "ZYX"));
}

// A natural swing as it plays: the position at the lift, every key between,
// the position at the landing.
function playedSwing(keys, step) {
    const points = [sampleTrack(keys, step.start_frame).pos];
    for (const key of keys)
        if (key.frame > step.start_frame && key.frame < step.end_frame)
            points.push(key.pos);
    points.push(sampleTrack(keys, step.end_frame).pos);
    return points.map(p => new THREE.Vector3(...p));
}

// The swing's curve: the parabola through lift (t = 0), mid (1/2), land (1).
function swingPoint(step, t) {
    const a = 2 * t * t - 3 * t + 1, b = -4 * t * t + 4 * t, c = 2 * t * t - t;
    return new THREE.Vector3(
        a * step.start[0] + b * step.mid[0] + c * step.end[0],
        a * step.start[1] + b * step.mid[1] + c * step.end[1],
        a * step.start[2] + b * step.mid[2] + c * step.end[2]);
}

// Each foot's colour, foot by foot: the SVG's palette (engine/writers/
// ff_write_svg.c, Tableau 10), so that a foot is the same colour in the
// preview, its legend and the walk's SVG.
const FOOT_COLOURS = Object.freeze(["#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f",
                                    "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac"]);

function footColourText(i) {
    return FOOT_COLOURS[i % FOOT_COLOURS.length];
}

function footColour(i) {
    return new THREE.Color(footColourText(i));
}

// The walk's extent and a length to size markers by: the median step, or a
// hundredth of the extent for a walk that never stepped.
function walkScale() {
    const box = new THREE.Box3();
    for (const track of [...walk.feet, walk.body, ...nodeTracks])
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

// A step's arc: the played path (natural) or the parabola (thesis), as points.
function swingArc(keys, step) {
    if (natural)
        return playedSwing(keys, step);
    const segments = 16;
    return Array.from({ length: segments + 1 }, (_, k) => swingPoint(step, k / segments));
}

// The four corners of a sole at a key, raised `lift` along the foot's up:
// heel left, heel right, toe right, toe left.
function soleCorners(key, basis, sole, lift) {
    const q = keyQuaternion(key);
    const at = (along, across) => new THREE.Vector3()
        .addScaledVector(basis.forward, along).addScaledVector(basis.side, across)
        .addScaledVector(basis.up, lift).applyQuaternion(q).add(new THREE.Vector3(...key.pos));
    const toe = sole.length - sole.heel, half = sole.width / 2;
    return [at(-sole.heel, half), at(-sole.heel, -half), at(toe, -half), at(toe, half)];
}

// The landings (discs facing normal_end, or the soles standing flat) and the
// swing arcs, one geometry of each per foot. Returns what the hook reads back:
// for each step (in walk.steps' order) its foot, its arc's range in its foot's
// arc geometry and its outline's first vertex in its foot's outline geometry.
function buildSteps(scene, colours, scale, spacing) {
    const radius = scale.step * 0.1;
    const disc = new THREE.CircleGeometry(radius, 20);
    const up = new THREE.Vector3(0, 0, 1); // the disc's own normal
    const basis = rigFacts && restBasis(rigFacts);
    const lift = rigFacts ? Math.min(spacing * 0.7, rigFacts.sole.length * 0.1) : 0;
    const records = new Array(walk.steps.length);
    walk.feet.forEach((foot, f) => {
        const count = walk.steps.filter(s => s.foot === foot.name).length;
        if (!count)
            return;
        const arc = [], plates = [], outline = [];
        const markers = rigFacts ? null : new THREE.InstancedMesh(disc,
            new THREE.MeshBasicMaterial({ color: colours[f], side: THREE.DoubleSide, transparent: true, opacity: 0.8 }),
            count);
        const arcs = new THREE.BufferGeometry(), outlines = rigFacts ? new THREE.BufferGeometry() : null;
        const matrix = new THREE.Matrix4();
        let i = 0;
        walk.steps.forEach((step, index) => {
            if (step.foot !== foot.name)
                return;
            const record = { foot: foot.name, arcs, outlines, arc: [arc.length, 0], outline: outline.length };
            if (rigFacts) {
                const c = soleCorners(flatAfter(foot.keys, step.end_frame), basis, rigFacts.sole, lift);
                plates.push(c[0], c[1], c[2], c[0], c[2], c[3]);
                outline.push(c[0], c[1], c[1], c[2], c[2], c[3], c[3], c[0]);
            } else {
                const normal = new THREE.Vector3(...step.normal_end).normalize();
                const turn = new THREE.Quaternion().setFromUnitVectors(up, normal);
                // lifted off the surface by about a sample's spacing: the points
                // are squares facing the camera, and would hide it
                const at = new THREE.Vector3(...step.end).addScaledVector(normal, Math.min(spacing * 0.7, radius));
                markers.setMatrixAt(i++, matrix.compose(at, turn, new THREE.Vector3(1, 1, 1)));
            }
            const points = swingArc(foot.keys, step);
            for (let k = 0; k + 1 < points.length; k++)
                arc.push(points[k], points[k + 1]);
            record.arc[1] = arc.length;
            records[index] = record;
        });
        if (markers)
            scene.add(markers);
        scene.add(new THREE.LineSegments(arcs.setFromPoints(arc), new THREE.LineBasicMaterial({ color: colours[f] })));
        if (rigFacts) {
            const material = new THREE.MeshBasicMaterial({ color: colours[f], side: THREE.DoubleSide, transparent: true, opacity: 0.55 });
            scene.add(new THREE.Mesh(new THREE.BufferGeometry().setFromPoints(plates), material));
            scene.add(new THREE.LineSegments(outlines.setFromPoints(outline), new THREE.LineBasicMaterial({ color: colours[f] })));
        }
    });
    return { records, lift };
}

// The legs' colours: in reach, and a foot farther from its hip than the leg is
// long (sRGB, as a CSS colour).
const LEG_COLOURS = Object.freeze({ reach: "#e8ebf2", overreach: "#ff3b30" });
// A pole this close to the leg's line (the sine of the angle between them)
// gives no direction to bend in: the next one is taken.
const POLE_LEAST = 0.2;

// A two-bone leg from hip to foot, thigh and shin each half its length: the
// knee is where the two bones meet, on the side of the first of `poles` that
// is not along the leg (its part square to the leg). A foot beyond the leg's
// length is reached for by the leg straight toward it: the knee half the
// leg's length from the hip, on the line to the foot. Returns {knee, over}.
// The poles always hold the body's forward and up, square to each other: no leg
// lies within POLE_LEAST of both, so one of them always gives the bend.
function solveLeg(hip, foot, length, poles) {
    const toFoot = new THREE.Vector3().subVectors(foot, hip);
    const distance = toFoot.length();
    const half = length / 2;
    const axis = distance > 0 ? toFoot.clone().divideScalar(distance) : new THREE.Vector3();
    if (distance > length)
        return { knee: hip.clone().addScaledVector(axis, half), over: true };
    let bend = null;
    for (const pole of poles) {
        const square = pole.clone().addScaledVector(axis, -pole.dot(axis));
        if (square.length() > POLE_LEAST * pole.length()) {
            bend = square.normalize();
            break;
        }
    }
    const rise = Math.sqrt(Math.max(half * half - distance * distance / 4, 0));
    return { knee: hip.clone().addScaledVector(axis, distance / 2).addScaledVector(bend, rise), over: false };
}

// The body's frame, as pairs of hips (indices into the feet) joined across:
// the hips on the left (along the rest side, +) and on the right each in
// order from back to front, paired in that order when there are as many on
// each side, else each left hip with the right one nearest along forward.
function hipPairs(basis) {
    const pivot = new THREE.Vector3(...legFacts.pivot);
    const local = legFacts.feet.map(foot => new THREE.Vector3(...foot.hip).sub(pivot));
    const side = local.map(v => v.dot(basis.side)), along = local.map(v => v.dot(basis.forward));
    const order = (a, b) => along[a] - along[b];
    const lefts = local.map((_, i) => i).filter(i => side[i] > 0).sort(order);
    const rights = local.map((_, i) => i).filter(i => side[i] < 0).sort(order);
    if (lefts.length === rights.length)
        return lefts.map((l, k) => [l, rights[k]]);
    if (!rights.length)
        return [];
    return lefts.map(l => [l, rights.reduce((best, r) =>
        Math.abs(along[r] - along[l]) < Math.abs(along[best] - along[l]) ? r : best)]);
}

// The legs (two sticks each, coloured per vertex) and the body's frame (the
// hips joined across, each hip to the pivot), moved every frame by posing.
// A foot with a knee pole target (targets[f], a point; null: none) bends its
// knee towards it: the target's offset from the hip is the first pole, the
// body's (and an aligned rig's foot's) the fallbacks when it lies along the leg.
function buildLegs(scene) {
    const basis = restBasis(rigFacts);
    const count = legFacts.feet.length;
    const sticks = new THREE.BufferGeometry();
    sticks.setAttribute("position", new THREE.BufferAttribute(new Float32Array(count * 4 * 3), 3));
    sticks.setAttribute("color", new THREE.BufferAttribute(new Float32Array(count * 4 * 3), 3));
    const legs = new THREE.LineSegments(sticks, new THREE.LineBasicMaterial({ vertexColors: true }));
    const pairs = hipPairs(basis);
    const frameGeometry = new THREE.BufferGeometry();
    frameGeometry.setAttribute("position",
        new THREE.BufferAttribute(new Float32Array((pairs.length + count) * 2 * 3), 3));
    const frame = new THREE.LineSegments(frameGeometry, new THREE.LineBasicMaterial({ color: 0xdddddd }));
    // the joints (hips, knees, the pivot), so that a knee reads as one
    const jointGeometry = new THREE.BufferGeometry();
    jointGeometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array((count * 2 + 1) * 3), 3));
    const size = Math.max(...legFacts.feet.map(f => f.leg_length)) * 0.035;
    const joints = new THREE.Points(jointGeometry, new THREE.PointsMaterial({ color: 0xdddddd, size }));
    const group = new THREE.Group();
    group.add(legs, frame, joints);
    scene.add(group);
    const pivot = new THREE.Vector3(...legFacts.pivot);
    const local = legFacts.feet.map(foot => new THREE.Vector3(...foot.hip).sub(pivot));
    const colours = { reach: new THREE.Color(LEG_COLOURS.reach), overreach: new THREE.Color(LEG_COLOURS.overreach) };
    const aligned = legFacts.body_mode === "aligned";
    const knees = legFacts.feet.map(() => new THREE.Vector3());
    // the legs as the body, the feet and the knee targets are at a frame
    function pose(body, feet, targets) {
        const q = keyQuaternion(body), at = new THREE.Vector3(...body.pos);
        const forward = basis.forward.clone().applyQuaternion(q), up = basis.up.clone().applyQuaternion(q);
        const stick = sticks.attributes.position, tint = sticks.attributes.color;
        const bone = frameGeometry.attributes.position, joint = jointGeometry.attributes.position;
        const hips = local.map(v => v.clone().applyQuaternion(q).add(at));
        feet.forEach((key, f) => {
            const foot = new THREE.Vector3(...key.pos);
            const poles = aligned ? [forward, basis.forward.clone().applyQuaternion(keyQuaternion(key)), up]
                : [forward, up];
            if (targets[f])
                poles.unshift(new THREE.Vector3().subVectors(targets[f], hips[f]));
            const leg = solveLeg(hips[f], foot, legFacts.feet[f].leg_length, poles);
            knees[f].copy(leg.knee);
            [hips[f], leg.knee, leg.knee, foot].forEach((p, k) => {
                stick.setXYZ(4 * f + k, p.x, p.y, p.z);
                const c = leg.over ? colours.overreach : colours.reach;
                tint.setXYZ(4 * f + k, c.r, c.g, c.b);
            });
            joint.setXYZ(2 * f, hips[f].x, hips[f].y, hips[f].z);
            joint.setXYZ(2 * f + 1, leg.knee.x, leg.knee.y, leg.knee.z);
        });
        pairs.forEach(([l, r], k) => {
            bone.setXYZ(2 * k, hips[l].x, hips[l].y, hips[l].z);
            bone.setXYZ(2 * k + 1, hips[r].x, hips[r].y, hips[r].z);
        });
        hips.forEach((hip, f) => {
            bone.setXYZ(2 * (pairs.length + f), hip.x, hip.y, hip.z);
            bone.setXYZ(2 * (pairs.length + f) + 1, at.x, at.y, at.z);
        });
        joint.setXYZ(2 * feet.length, at.x, at.y, at.z);
        for (const attribute of [stick, tint, bone, joint])
            attribute.needsUpdate = true;
        for (const geometry of [sticks, frameGeometry, jointGeometry])
            geometry.computeBoundingSphere();
    }
    // what the hook reads back: the joints and colours as drawn
    function drawn() {
        const stick = sticks.attributes.position, tint = sticks.attributes.color;
        const bone = frameGeometry.attributes.position;
        const point = (a, i) => [a.getX(i), a.getY(i), a.getZ(i)];
        const feet = Object.fromEntries(walk.feet.map((foot, f) => {
            const colour = "#" + new THREE.Color(tint.getX(4 * f), tint.getY(4 * f), tint.getZ(4 * f)).getHexString();
            return [foot.name, { hip: point(stick, 4 * f), knee: point(stick, 4 * f + 1), foot: point(stick, 4 * f + 3),
                                 colour, overreach: colour === LEG_COLOURS.overreach }];
        }));
        const segments = [];
        for (let i = 0; i < bone.count; i += 2)
            segments.push([point(bone, i), point(bone, i + 1)]);
        return { shown: group.visible, feet, frame: segments };
    }
    return { group, pose, drawn, knees };
}

// The upper body's colours (sRGB, as CSS colours): the spine, arms and head;
// the knee pole targets' crosses and their faint lines to the knees.
const UPPER_COLOURS = Object.freeze({ spine: "#ffc857", pole: "#c58cff" });
// An arm's length, the head's forward line and a knee target's cross, as
// fractions of the mean leg (the rig's, or without it the body's mean distance
// to the feet at the walk's first frame).
const ARM_FRACTION = 0.6, LOOK_FRACTION = 0.25, CROSS_FRACTION = 0.12, HEAD_FRACTION = 0.05;

// The spine's segments, as pairs of node indices (-1: the body's pivot): a
// biped (two feet or fewer, as the engine counts it) from the pivot up through
// the pelvis, chest, shoulders and head, its tail from the pelvis; a multiped's
// pelvis and tail behind the pivot, its chest, shoulders and head in front;
// then each arm's root joined to the chest (else the shoulders, else the
// pivot). Roles the walk has not are left out of the chain.
function spineSegments() {
    const index = role => nodeTracks.findIndex(n => n.role === role);
    const chain = (from, roles) => {
        const out = [];
        for (const i of roles.map(index).filter(i => i >= 0)) {
            out.push([from, i]);
            from = i;
        }
        return out;
    };
    const trunk = walk.feet.length <= 2
        ? [...chain(-1, ["pelvis", "chest", "shoulders", "head"]), ...chain(index("pelvis"), ["tail"])]
        : [...chain(-1, ["pelvis", "tail"]), ...chain(-1, ["chest", "shoulders", "head"])];
    const shoulder = index("chest") >= 0 ? index("chest") : index("shoulders");
    const arms = nodeTracks.map((n, i) => i).filter(i => nodeTracks[i].role === "arm");
    return [...trunk, ...arms.map(i => [shoulder, i])];
}

// The mean leg the upper body is sized by.
function meanLeg() {
    if (legFacts)
        return legFacts.feet.reduce((sum, f) => sum + f.leg_length, 0) / legFacts.feet.length;
    const body = new THREE.Vector3(...walk.body.keys[0].pos);
    const reach = walk.feet.map(f => body.distanceTo(new THREE.Vector3(...f.keys[0].pos)));
    return Math.max(reach.reduce((sum, d) => sum + d, 0) / Math.max(reach.length, 1), 1e-3);
}

// The upper body: the spine, the arms, the head and the knee targets, moved
// every frame by posing. The rest axes are the rig's, or without it Y up and Z
// forward (as the feet's boxes are).
function buildUpper(scene) {
    const basis = rigFacts ? restBasis(rigFacts) : {
        side: new THREE.Vector3(1, 0, 0), up: new THREE.Vector3(0, 1, 0), forward: new THREE.Vector3(0, 0, 1) };
    const leg = meanLeg();
    const armLength = ARM_FRACTION * leg, lookLength = LOOK_FRACTION * leg, cross = CROSS_FRACTION * leg;
    const spine = spineSegments();
    const arms = nodeTracks.map((n, i) => i).filter(i => nodeTracks[i].role === "arm");
    const knees = nodeTracks.map((n, i) => i).filter(i => nodeTracks[i].role === "knee");
    const head = nodeTracks.findIndex(n => n.role === "head");
    const kneeFoot = knees.map(i => walk.feet.findIndex(f => f.name === nodeTracks[i].foot));
    const lines = count => {
        const geometry = new THREE.BufferGeometry();
        geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(Math.max(count, 1) * 3), 3));
        geometry.setDrawRange(0, count);
        return geometry;
    };
    const colour = new THREE.Color(UPPER_COLOURS.spine), poleColour = new THREE.Color(UPPER_COLOURS.pole);
    // the spine, the arms and the head's forward line: one set of sticks
    const sticks = lines(2 * (spine.length + arms.length + (head >= 0 ? 1 : 0)));
    const crosses = lines(6 * knees.length), poleLines = lines(2 * knees.length);
    const dots = lines(nodeTracks.length + 1);
    const size = leg * 0.035;
    const group = new THREE.Group();
    const poles = new THREE.LineSegments(poleLines,
        new THREE.LineBasicMaterial({ color: poleColour, transparent: true, opacity: 0.5 }));
    group.add(new THREE.LineSegments(sticks, new THREE.LineBasicMaterial({ color: colour })),
        new THREE.LineSegments(crosses, new THREE.LineBasicMaterial({ color: poleColour })), poles,
        new THREE.Points(dots, new THREE.PointsMaterial({ color: colour, size })));
    const headBall = head >= 0 ? new THREE.Mesh(new THREE.SphereGeometry(HEAD_FRACTION * leg, 16, 10),
        // lit, but never dark against the background from its unlit side
        new THREE.MeshStandardMaterial({ color: colour, emissive: colour, emissiveIntensity: 0.45, roughness: 0.6 }))
        : null;
    if (headBall)
        group.add(headBall);
    scene.add(group);
    const headOffset = 2 * (spine.length + arms.length);
    // the upper body as its nodes are at a frame; pivot: the body's played
    // position; legKnees: the knees the legs are drawn with (null: none)
    function pose(pivot, keys, legKnees) {
        const at = keys.map(key => new THREE.Vector3(...key.pos));
        const turn = keys.map(keyQuaternion);
        const point = i => (i < 0 ? pivot : at[i]);
        const stick = sticks.attributes.position, mark = crosses.attributes.position;
        const line = poleLines.attributes.position, dot = dots.attributes.position;
        const put = (attribute, i, p) => attribute.setXYZ(i, p.x, p.y, p.z);
        spine.forEach(([a, b], k) => {
            put(stick, 2 * k, point(a));
            put(stick, 2 * k + 1, point(b));
        });
        arms.forEach((i, k) => {
            const down = basis.up.clone().applyQuaternion(turn[i]).negate();
            put(stick, 2 * (spine.length + k), at[i]);
            put(stick, 2 * (spine.length + k) + 1, at[i].clone().addScaledVector(down, armLength));
        });
        if (head >= 0) {
            const look = basis.forward.clone().applyQuaternion(turn[head]);
            put(stick, headOffset, at[head]);
            put(stick, headOffset + 1, at[head].clone().addScaledVector(look, lookLength));
            headBall.position.copy(at[head]);
        }
        knees.forEach((i, k) => {
            [basis.side, basis.up, basis.forward].forEach((axis, a) => {
                const d = axis.clone().applyQuaternion(turn[i]).multiplyScalar(cross / 2);
                put(mark, 6 * k + 2 * a, at[i].clone().sub(d));
                put(mark, 6 * k + 2 * a + 1, at[i].clone().add(d));
            });
            put(line, 2 * k, at[i]);
            put(line, 2 * k + 1, legKnees && kneeFoot[k] >= 0 ? legKnees[kneeFoot[k]] : at[i]);
        });
        at.forEach((p, i) => put(dot, i, p));
        put(dot, nodeTracks.length, pivot);
        for (const geometry of [sticks, crosses, poleLines, dots]) {
            geometry.attributes.position.needsUpdate = true;
            geometry.computeBoundingSphere();
        }
    }
    // what the hook reads back, as drawn
    function drawn() {
        const stick = sticks.attributes.position, mark = crosses.attributes.position;
        const line = poleLines.attributes.position, dot = dots.attributes.position;
        const read = (a, i) => [a.getX(i), a.getY(i), a.getZ(i)];
        const segments = spine.map((_, k) => [read(stick, 2 * k), read(stick, 2 * k + 1)]);
        const armEnds = Object.fromEntries(arms.map((i, k) => [nodeTracks[i].name,
            { root: read(stick, 2 * (spine.length + k)), hand: read(stick, 2 * (spine.length + k) + 1) }]));
        const kneeMarks = Object.fromEntries(knees.map((i, k) => [nodeTracks[i].name, {
            foot: nodeTracks[i].foot,
            target: read(dot, i),
            cross: [0, 1, 2].map(a => [read(mark, 6 * k + 2 * a), read(mark, 6 * k + 2 * a + 1)]),
            knee: poles.visible ? read(line, 2 * k + 1) : null,
        }]));
        return {
            shown: group.visible,
            nodes: Object.fromEntries(nodeTracks.map((n, i) => [n.name, { role: n.role, pos: read(dot, i) }])),
            spine: segments,
            arms: armEnds,
            head: head >= 0 ? { pos: headBall.position.toArray(), look: read(stick, headOffset + 1) } : null,
            knees: kneeMarks,
            armLength,
            lookLength,
        };
    }
    // the foot each knee target belongs to, by the walk's feet (-1: none)
    const targetOf = walk.feet.map((_, f) => knees[kneeFoot.indexOf(f)] ?? -1);
    return { group, poles, pose, drawn, targetOf };
}

// A foot: its sole as a box heel to toe, the sole's width, on the sole's plane
// (in the rig's rest frame, posed by the key), or without the rig a box about
// the key point, Y up and Z forward.
function footGeometry(s) {
    if (!rigFacts)
        return new THREE.BoxGeometry(s * 0.12, s * 0.05, s * 0.22);
    const sole = rigFacts.sole, thickness = sole.length * 0.08;
    const box = new THREE.BoxGeometry(sole.width, thickness, sole.length);
    box.translate(0, thickness / 2, sole.length / 2 - sole.heel);
    return box.applyMatrix4(restBasis(rigFacts).matrix);
}

function buildRig(scene, colours, scale) {
    const s = scale.step;
    const feet = walk.feet.map((foot, f) => {
        const mesh = new THREE.Mesh(footGeometry(s),
            new THREE.MeshStandardMaterial({ color: colours[f], roughness: 0.6 }));
        mesh.name = foot.name;
        scene.add(mesh);
        return mesh;
    });
    const body = new THREE.Mesh(new THREE.BoxGeometry(s * 0.25, s * 0.12, s * 0.3),
        new THREE.MeshStandardMaterial({ color: 0xdddddd, roughness: 0.5 }));
    body.name = walk.body.name;
    scene.add(body);
    // a line from the body to each foot, moved every frame (without the
    // rig's legs, or with them turned off)
    const spokes = new THREE.BufferGeometry();
    spokes.setAttribute("position", new THREE.BufferAttribute(new Float32Array(walk.feet.length * 6), 3));
    const spokeLines = new THREE.LineSegments(spokes, new THREE.LineBasicMaterial({ color: 0x9aa0aa }));
    scene.add(spokeLines);
    return { feet, body, spokes, spokeLines, legs: legFacts ? buildLegs(scene) : null,
             upper: nodeTracks.length ? buildUpper(scene) : null };
}

function fillLegend(colours) {
    const legend = document.getElementById("legend");
    walk.feet.forEach((foot, f) => {
        const item = document.createElement("li");
        const swatch = document.createElement("span");
        swatch.style.background = footColourText(f);
        item.append(swatch, foot.name);
        legend.append(item);
    });
}

// The page's note on what it draws, for this walk.
function describe() {
    const feet = rigFacts
        ? `Each foot is its sole (rig ${rigFacts.name}: heel to toe, its width), posed by its keys`
        : "Feet are boxes at their keys" + (natural ? " (give footfall preview --rig RIG for their soles)" : "");
    const arcs = natural ? "lines are the swings as played, through their keys"
        : "arcs are the parabola through each swing's lift, mid and landing";
    const landings = rigFacts ? "plates are the soles where each landing stands flat" : "discs mark the landings";
    const targets = nodeTracks.some(n => n.role === "knee");
    const legs = legFacts ? "; legs run hip, knee, foot (thigh and shin half the leg each, the knee bent "
        + (targets ? "towards its pole target" : "forward") + "), "
        + "red where the foot is beyond the leg's length; the body's frame joins the hips" : "";
    const has = role => nodeTracks.some(n => n.role === role);
    const parts = [spineSegments().length ? "the spine from the body's pivot through its nodes" : null,
        has("arm") ? `each arm hanging ${ARM_FRACTION} of the mean leg along its down` : null,
        has("head") ? "the head a ball with a line along its forward" : null,
        targets ? "the knee targets crosses" + (legFacts ? " with a faint line to their knees" : "") : null];
    const upper = nodeTracks.length ? "; the upper body is sticks: " + parts.filter(Boolean).join(", ") : "";
    const how = natural ? "moving linearly between keys, as every format plays a natural walk"
        : "moving linearly between keys";
    document.getElementById("how").textContent =
        `${feet}; feet and body ${how}; ${arcs}; ${landings}${legs}${upper}. Drag to orbit, scroll to zoom.`;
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
    const colours = walk.feet.map((_, f) => footColour(f));
    const steps = buildSteps(scene, colours, scale, spacing);
    const rig = buildRig(scene, colours, scale);
    fillLegend(colours);
    describe();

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
    const legsBox = document.getElementById("legs");
    const upperBox = document.getElementById("upper");
    scrubber.min = String(first);
    scrubber.max = String(last);
    // drawn only when something changed: a paused page costs nothing
    const state = { frame: first, playing: false, rendered: 0, dirty: true, clock: performance.now() };

    function show(frame) {
        state.frame = Math.min(Math.max(frame, first), last);
        const spokes = rig.spokes.attributes.position;
        const body = sampleTrack(walk.body.keys, state.frame);
        setPose(rig.body, body);
        const keys = walk.feet.map((foot, f) => {
            const key = sampleTrack(foot.keys, state.frame);
            setPose(rig.feet[f], key);
            spokes.setXYZ(2 * f, body.pos[0], body.pos[1], body.pos[2]);
            spokes.setXYZ(2 * f + 1, key.pos[0], key.pos[1], key.pos[2]);
            return key;
        });
        spokes.needsUpdate = true;
        // the upper body's nodes, played like the feet; the knee targets bend the legs
        const nodes = nodeTracks.map(node => sampleTrack(node.keys, state.frame));
        const targets = walk.feet.map((_, f) => (rig.upper && rig.upper.targetOf[f] >= 0
            ? new THREE.Vector3(...nodes[rig.upper.targetOf[f]].pos) : null));
        if (rig.legs)
            rig.legs.pose(body, keys, targets);
        if (rig.upper)
            rig.upper.pose(new THREE.Vector3(...body.pos), nodes, rig.legs ? rig.legs.knees : null);
        scrubber.value = String(state.frame);
        shownFrame.value = formatFrame(state.frame);
        state.dirty = true;
    }
    function setPlaying(on) {
        state.playing = on;
        state.clock = performance.now();
        play.textContent = on ? "Pause" : "Play";
    }

    // the legs and the body's frame, or (off, or without the rig) the body's
    // box and a line from it to each foot; and the upper body, its knee
    // targets' lines to the knees only with the legs
    function showLegs() {
        const on = rig.legs !== null && legsBox.checked;
        if (rig.legs)
            rig.legs.group.visible = on;
        rig.spokeLines.visible = rig.body.visible = !on;
        if (rig.upper) {
            rig.upper.group.visible = upperBox.checked;
            rig.upper.poles.visible = on;
        }
        state.dirty = true;
    }
    legsBox.parentElement.hidden = rig.legs === null;
    legsBox.disabled = rig.legs === null;
    legsBox.addEventListener("change", showLegs);
    upperBox.parentElement.hidden = rig.upper === null;
    upperBox.disabled = rig.upper === null;
    upperBox.addEventListener("change", showLegs);
    showLegs();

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
        footSoles() {
            if (!rigFacts)
                return null;
            const basis = restBasis(rigFacts);
            return Object.fromEntries(walk.feet.map((foot, f) => {
                // the drawn box's extent along the rest axes: its bottom face's
                // heel and toe ends, on its middle line, and its width
                const mesh = rig.feet[f], at = mesh.geometry.attributes.position;
                const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
                const v = new THREE.Vector3();
                for (let i = 0; i < at.count; i++) {
                    v.fromBufferAttribute(at, i);
                    [basis.forward, basis.side, basis.up].forEach((axis, a) => {
                        lo[a] = Math.min(lo[a], v.dot(axis));
                        hi[a] = Math.max(hi[a], v.dot(axis));
                    });
                }
                mesh.updateMatrixWorld(true);
                const point = along => mesh.localToWorld(new THREE.Vector3()
                    .addScaledVector(basis.forward, along).addScaledVector(basis.side, (lo[1] + hi[1]) / 2)
                    .addScaledVector(basis.up, lo[2])).toArray();
                const up = basis.up.clone().applyQuaternion(mesh.quaternion).toArray();
                return [foot.name, { heel: point(lo[0]), toe: point(hi[0]), width: hi[1] - lo[1], up }];
            }));
        },
        swingArcs: () => steps.records.map(r => {
            const at = r.arcs.attributes.position, points = [];
            for (let i = r.arc[0]; i < r.arc[1]; i += 2)
                points.push([at.getX(i), at.getY(i), at.getZ(i)]);
            if (r.arc[1] > r.arc[0])
                points.push([at.getX(r.arc[1] - 1), at.getY(r.arc[1] - 1), at.getZ(r.arc[1] - 1)]);
            return { foot: r.foot, points };
        }),
        landingSoles() {
            if (!rigFacts)
                return null;
            return steps.records.map(r => {
                const at = r.outlines.attributes.position;
                const corners = [0, 2, 4, 6].map(i => [at.getX(r.outline + i), at.getY(r.outline + i), at.getZ(r.outline + i)]);
                return { foot: r.foot, corners };
            });
        },
        landingLift: steps.lift,
        legs: () => (rig.legs ? rig.legs.drawn() : null),
        legColours: LEG_COLOURS,
        footColours: walk.feet.map((_, f) => footColourText(f)),
        upperBody: () => (rig.upper ? rig.upper.drawn() : null),
        upperColours: UPPER_COLOURS,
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

// Ready-made params for the job types that build their own geometry. A preset is offered only
// when its job type exists on the server; its params fill the generated form. A preset whose
// params are a function builds them from the selected input mesh's record (id, stats).

export const PRESETS = {
  implicit: [
    {
      name: 'Blended spheres minus a cylinder',
      params: {
        resolution: 128, color_by: 'curvature',
        scene: { op: 'difference', children: [
          { op: 'blend', mode: 'union', p: 6, children: [
            { op: 'sphere', center: [-0.6, 0, 0], radius: 1 },
            { op: 'sphere', center: [0.8, 0, 0], radius: 0.8 }] },
          { op: 'transform', rotate_deg: [90, 0, 0], child: { op: 'cylinder', radius: 0.3 } }] },
      },
    },
    {
      name: 'CSG: rounded cube with three holes',
      params: {
        resolution: 128,
        scene: { op: 'difference', children: [
          { op: 'intersection', children: [
            { op: 'box', min: [-1, -1, -1], max: [1, 1, 1] },
            { op: 'sphere', center: [0, 0, 0], radius: 1.35 }] },
          { op: 'union', children: [
            { op: 'cylinder', axis: [1, 0, 0], radius: 0.5 },
            { op: 'cylinder', axis: [0, 1, 0], radius: 0.5 },
            { op: 'cylinder', axis: [0, 0, 1], radius: 0.5 }] }] },
      },
    },
    {
      name: 'Gyroid inside a sphere',
      params: {
        resolution: 120,
        scene: { op: 'intersection', children: [
          { op: 'gyroid', scale: 4 },
          { op: 'sphere', center: [0, 0, 0], radius: 1.5 }] },
        bounds: { min: [-1.6, -1.6, -1.6], max: [1.6, 1.6, 1.6] },
      },
    },
    {
      name: 'Torus blended with a cone',
      params: {
        resolution: 128, color_by: 'curvature',
        scene: { op: 'blend', mode: 'union', p: 8, children: [
          { op: 'torus', center: [0, 0, 0], major: 1, minor: 0.3, axis: [0, 1, 0] },
          { op: 'cone', center: [0, -0.6, 0], axis: [0, 1, 0], radius: 0.6, height: 1.6 }] },
      },
    },
    {
      // A scene `mesh` node: the selected input mesh's signed distance, with a ball blended on
      // at the side of its box.
      name: 'The input mesh blended with a ball',
      params: (mesh) => {
        const { min, max } = mesh.stats.bbox;
        const size = max.map((x, i) => x - min[i]);
        const diag = Math.hypot(...size);
        const radius = 0.3 * Math.min(...size.filter((x) => x > 0));
        return {
          resolution: 96,
          scene: { op: 'blend', mode: 'union', p: 60 / diag, children: [
            { op: 'mesh', mesh: mesh.id },
            { op: 'sphere', center: [max[0], (min[1] + max[1]) / 2, (min[2] + max[2]) / 2], radius }] },
        };
      },
    },
  ],
  levelset: [
    {
      name: 'Close the hole in a drilled slab',
      params: {
        resolution: 96,
        source: { op: 'difference', children: [
          { op: 'box', min: [-0.7, -0.7, -0.2], max: [0.7, 0.7, 0.2] },
          { op: 'cylinder', axis: [0, 0, 1], radius: 0.05 }] },
        operations: [{ op: 'close', distance: 0.12 }],
      },
    },
    {
      name: 'Morph a sphere into a torus',
      params: {
        resolution: 96,
        source: { op: 'sphere', center: [0, 0, 0], radius: 0.6 },
        bounds: { min: [-1.2, -1.2, -1.2], max: [1.2, 1.2, 1.2] },
        operations: [{ op: 'morph', time: 2, target: { op: 'torus', center: [0, 0, 0], major: 0.7, minor: 0.25, axis: [0, 0, 1] } }],
      },
    },
    {
      name: 'Dilate, smooth and swirl a CSG shape',
      params: {
        resolution: 96,
        source: { op: 'union', children: [
          { op: 'box', min: [-0.5, -0.15, -0.15], max: [0.5, 0.15, 0.15] },
          { op: 'sphere', center: [0.5, 0, 0], radius: 0.25 }] },
        bounds: { min: [-1, -1, -1], max: [1, 1, 1] },
        operations: [{ op: 'dilate', distance: 0.05 }, { op: 'smooth', iterations: 40 },
          { op: 'advect', time: 0.5, velocity: { swirl: { center: [0, 0, 0], axis: [0, 0, 1], strength: 4, radius: 0.6 } } },
          { op: 'reinitialize', iterations: 20 }],
      },
    },
  ],
  // The scenes of examples/fluid/ (README).
  fluid: [
    {
      name: 'Dam break in a tank',
      params: {
        domain: { min: [0, 0, 0], max: [2, 1, 0.5], resolution: 64 }, frames: 100, fps: 30,
        fluid: { op: 'box', min: [0, 0, 0], max: [0.5, 0.6, 0.5] },
      },
    },
    {
      name: 'A drop into a pool',
      params: {
        domain: { min: [0, 0, 0], max: [1, 1, 1], resolution: 48 }, frames: 60, fps: 30,
        fluid: { op: 'union', children: [
          { op: 'box', min: [0, 0, 0], max: [1, 0.3, 1] },
          { op: 'sphere', center: [0.5, 0.72, 0.5], radius: 0.12 }] },
      },
    },
    {
      name: 'Dam break around a pillar',
      params: {
        domain: { min: [0, 0, 0], max: [2, 1, 1], resolution: 48 }, frames: 75, fps: 30,
        fluid: { op: 'box', min: [0, 0, 0], max: [0.45, 0.7, 1] },
        solids: { op: 'cylinder', center: [1.1, 0.5, 0.5], axis: [0, 1, 0], radius: 0.16, height: 1.2 },
      },
    },
  ],
  curve: [
    { name: 'B-spline tube', params: { kind: 'bspline', points: [[0, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1], [0, 1, 1], [0, 0, 1]], tube_radius: 0.05 } },
    { name: 'Cubic Bézier by subdivision', params: { kind: 'bezier', points: [[0, 0, 0], [1, 2, 0], [3, 2, 0], [4, 0, 1]], method: 'subdivide', levels: 5 } },
    { name: 'Hermite spline', params: { kind: 'hermite', points: [[0, 0, 0], [1, 1, 0], [2, 0, 0]], tangents: [[1, 2, 0], [1, 0, 0], [1, -2, 0]], tube_radius: 0.04 } },
    { name: 'Degree-6 Bézier', params: { kind: 'bezier', points: [[0, 0, 0], [0.5, 1, 0.2], [1, -1, 0.4], [1.5, 1, 0.6], [2, -1, 0.8], [2.5, 1, 1], [3, 0, 1.2]], tube_radius: 0.03 } },
  ],
};

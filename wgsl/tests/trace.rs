//! `WgslShader::trace_quad`: every named value of a run on one quad, per lane, in
//! source order, with the lanes that ran it and the helper lanes. The values are
//! derived by hand per lane.

use quadraster::quad::{LaneMask, Quad, F4};
use quadraster::render::TraceRow;
use quadraster_wgsl::{WgslShader, TRACE_LIMIT};

/// One quad whose `@location(0)` is `x` and `@location(1)` is `y` lane by lane (the
/// barycentrics are the values, the vertex attributes 0 and 1), lanes `live` live.
fn trace(src: &str, x: [f32; 4], y: [f32; 4], live: LaneMask) -> Vec<TraceRow> {
    let mut s = WgslShader::new("trace.wgsl", src).unwrap_or_else(|e| panic!("{e}"));
    s.map_location(0, 0).unwrap();
    s.map_location(1, 1).unwrap();
    let (v0, v1, v2) = ([0.0f32, 0.0], [1.0f32, 0.0], [0.0f32, 1.0]);
    let (bx, by) = (F4(x), F4(y));
    let q = Quad {
        x: 10,
        y: 20,
        live,
        coverage: live,
        bary_linear: [F4::ONE - bx - by, bx, by],
        bary: [F4::ONE - bx - by, bx, by],
        depth: F4::splat(0.5),
        inv_w: F4::splat(0.25),
        front_facing: true,
        primitive_id: 7,
        varyings: [&v0, &v1, &v2],
    };
    let t = s.trace_quad(&q).unwrap_or_else(|e| panic!("{e}"));
    assert!(!t.truncated);
    t.rows
}

const BRANCH: &str = "@fragment
fn main(@location(0) x: f32, @location(1) y: f32) -> @location(0) vec4<f32> {
    let a = x * 2.0;
    var acc = 1.0;
    if x > 1.5 {
        let b = a + 1.0;
        acc = b;
    } else {
        acc = -a;
    }
    let w = dpdxFine(a);
    let flag = acc > 0.0;
    let n = i32(x);
    return vec4<f32>(acc, w, f32(n), select(0.0, 1.0, flag));
}";

#[test]
fn names_lines_types_values_and_masks() {
    // Lane 3 is a helper: it runs (its a feeds lane 2's dpdx) but is not live.
    let live = LaneMask(0b0111);
    let rows = trace(BRANCH, [1.0, 2.0, 3.0, 0.5], [0.0; 4], live);
    // The arguments first, as the call starts.
    let vals = |r: &TraceRow| r.lanes.clone().map(|v| v[0]);
    assert_eq!(vals(&rows[0]), [1.0, 2.0, 3.0, 0.5]);
    assert_eq!(vals(&rows[1]), [0.0; 4]);
    let args: Vec<(&str, &str, u32)> = rows[..2]
        .iter()
        .map(|r| (r.name.as_str(), r.kind, r.line))
        .collect();
    assert_eq!(args, [("x", "arg", 2), ("y", "arg", 2)]);
    let rows = &rows[2..];
    let summary: Vec<(&str, &str, u32, &str)> = rows
        .iter()
        .map(|r| (r.name.as_str(), r.kind, r.line, r.ty.as_str()))
        .collect();
    assert_eq!(
        summary,
        [
            ("a", "let", 3, "f32"),
            ("acc", "var", 4, "f32"),
            ("b", "let", 6, "f32"),
            ("acc", "var", 7, "f32"),
            ("acc", "var", 9, "f32"),
            ("w", "let", 11, "f32"),
            ("flag", "let", 12, "bool"),
            ("n", "let", 13, "i32"),
        ]
    );
    let all = [true; 4];
    // a = 2x.
    assert_eq!(vals(&rows[0]), [2.0, 4.0, 6.0, 1.0]);
    assert_eq!(rows[0].active, all);
    assert_eq!(rows[0].helper, [false, false, false, true]);
    // The initialiser, in every lane.
    assert_eq!(vals(&rows[1]), [1.0; 4]);
    // The accept branch runs lanes 1 and 2 (x > 1.5); its store leaves the others.
    assert_eq!(rows[2].active, [false, true, true, false]);
    assert_eq!(vals(&rows[2])[1..3], [5.0, 7.0]);
    assert_eq!(vals(&rows[3]), [1.0, 5.0, 7.0, 1.0]);
    assert_eq!(rows[3].active, [false, true, true, false]);
    // The reject branch: lanes 0 and 3 (the helper included) store -a.
    assert_eq!(vals(&rows[4]), [-2.0, 5.0, 7.0, -1.0]);
    assert_eq!(rows[4].active, [true, false, false, true]);
    // dpdxFine pairs lanes (0, 1) and (2, 3): 4 - 2 and 1 - 6 (the helper's a).
    assert_eq!(vals(&rows[5]), [2.0, 2.0, -5.0, -5.0]);
    assert_eq!(vals(&rows[6]), [0.0, 1.0, 1.0, 0.0]);
    assert_eq!(vals(&rows[7]), [1.0, 2.0, 3.0, 0.0]);
    for r in rows {
        assert_eq!(r.helper, [false, false, false, true], "{}", r.name);
    }
}

#[test]
fn loop_rows_repeat_and_discard_makes_helpers() {
    let src = "@fragment
fn main(@location(0) x: f32) -> @location(0) vec4<f32> {
    var s = vec2<f32>(0.0, 1.0);
    for (var i = 0u; i < u32(x); i++) {
        s = s + vec2<f32>(1.0, 2.0);
    }
    if x < 1.0 { discard; }
    let last = s.y;
    return vec4<f32>(s, last, 1.0);
}";
    // Lane 0 loops once, lane 1 twice, lane 2 three times, lane 3 not at all and
    // discards.
    let rows = trace(src, [1.0, 2.0, 3.0, 0.0], [0.0; 4], LaneMask::ALL);
    let stores: Vec<&TraceRow> = rows
        .iter()
        .filter(|r| r.name == "s" && r.line == 5)
        .collect();
    assert_eq!(stores.len(), 3, "one row per iteration");
    assert_eq!(stores[0].active, [true, true, true, false]);
    assert_eq!(stores[1].active, [false, true, true, false]);
    assert_eq!(stores[2].active, [false, false, true, false]);
    assert_eq!(stores[2].ty, "vec2<f32>");
    assert_eq!(stores[2].lanes[2], [3.0, 7.0]);
    assert_eq!(stores[2].lanes[1], [2.0, 5.0]);
    let last = rows
        .iter()
        .find(|r| r.name == "last")
        .expect("a row for last");
    assert_eq!(last.line, 8);
    assert_eq!(last.lanes.clone().map(|v| v[0]), [3.0, 5.0, 7.0, 1.0]);
    // The discarded lane runs on as a helper.
    assert_eq!(last.active, [true; 4]);
    assert_eq!(last.helper, [false, false, false, true]);
    // Before the discard, no lane was a helper.
    assert_eq!(stores[0].helper, [false; 4]);
}

#[test]
fn a_long_loop_stops_at_the_limit() {
    let src = "@fragment
fn main(@location(0) x: f32) -> @location(0) vec4<f32> {
    var s = 0.0;
    for (var i = 0; i < 10000; i++) { s = s + x; }
    return vec4<f32>(s);
}";
    let s = WgslShader::new("long.wgsl", src).unwrap();
    let v = [0.0f32];
    let q = Quad {
        x: 0,
        y: 0,
        live: LaneMask::ALL,
        coverage: LaneMask::ALL,
        bary_linear: [F4::ONE, F4::ZERO, F4::ZERO],
        bary: [F4::ONE, F4::ZERO, F4::ZERO],
        depth: F4::ZERO,
        inv_w: F4::ONE,
        front_facing: true,
        primitive_id: 0,
        varyings: [&v, &v, &v],
    };
    let t = s.trace_quad(&q).unwrap();
    assert!(t.truncated);
    assert_eq!(t.rows.len(), TRACE_LIMIT);
}

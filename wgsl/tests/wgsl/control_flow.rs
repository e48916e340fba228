//! Structured control flow under the quad's execution mask: each lane takes its own
//! path, and the values are derived by hand per lane.

use quadraster::quad::LaneMask;

use super::{run, run_x, shader};

fn wrap(body: &str) -> String {
    format!(
        "{body}
@fragment
fn main(@location(0) x: f32, @location(1) y: f32) -> @location(0) vec4<f32> {{
    return vec4<f32>(f(x, y), 0.0, 0.0, 1.0);
}}"
    )
}

#[test]
fn if_else_per_lane() {
    let s = shader(&wrap(
        "fn f(x: f32, y: f32) -> f32 {
            var r = 0.0;
            if x < 2.0 { r = 10.0; } else if x < 3.0 { r = 20.0; } else { r = 30.0; }
            return r + x;
        }",
    ));
    assert_eq!(run_x(&s, [1.0, 2.0, 3.0, 0.5]), [11.0, 22.0, 33.0, 10.5]);
}

#[test]
fn early_return_per_lane() {
    // Lanes that return leave the mask; the others go on and are changed later.
    let s = shader(&wrap(
        "fn f(x: f32, y: f32) -> f32 {
            if x > 2.0 { return -1.0; }
            var r = x * 2.0;
            if x > 1.0 { return r; }
            r = r + 100.0;
            return r;
        }",
    ));
    assert_eq!(run_x(&s, [1.0, 2.0, 3.0, 0.0]), [102.0, 4.0, -1.0, 100.0]);
}

#[test]
fn switch_with_fallthrough_and_default() {
    let s = shader(&wrap(
        "fn f(x: f32, y: f32) -> f32 {
            var r = 0.0;
            switch i32(x) {
                case 0, 1: { r = 5.0; }
                case 2: { r = 7.0; if y > 0.5 { break; } r = r + 1.0; }
                default: { r = -3.0; }
            }
            return r;
        }",
    ));
    let (out, _) = run(
        &s,
        [0.0, 1.0, 2.0, 9.0],
        [0.0, 0.0, 0.0, 0.0],
        LaneMask::ALL,
    );
    assert_eq!(out[0], [5.0, 5.0, 8.0, -3.0]);
    // The break in case 2 leaves it early.
    let (out, _) = run(
        &s,
        [2.0, 2.0, 2.0, 2.0],
        [0.0, 0.75, 0.0, 0.75],
        LaneMask::ALL,
    );
    assert_eq!(out[0], [8.0, 7.0, 8.0, 7.0]);
}

#[test]
fn loops_break_and_continue_per_lane() {
    // Sum of the odd integers below x, stopping once the sum passes 10:
    // x = 4: 1 + 3 = 4; x = 6: 1 + 3 + 5 = 9; x = 9: 1 + 3 + 5 + 7 = 16 (breaks);
    // x = 0: 0.
    let s = shader(&wrap(
        "fn f(x: f32, y: f32) -> f32 {
            var s = 0.0;
            for (var i = 0; f32(i) < x; i++) {
                if i % 2 == 0 { continue; }
                s += f32(i);
                if s > 10.0 { break; }
            }
            return s;
        }",
    ));
    assert_eq!(run_x(&s, [4.0, 6.0, 9.0, 0.0]), [4.0, 9.0, 16.0, 0.0]);
}

#[test]
fn while_and_loop_with_break_if() {
    // while: halvings of x until below 1 (x = 8: 4 steps, 3: 2, 0.5: 0, 16: 5);
    // loop/continuing/break if: the same count plus one, from a do-while.
    let s = shader(&wrap(
        "fn f(x: f32, y: f32) -> f32 {
            var v = x;
            var n = 0.0;
            while v >= 1.0 { v = v * 0.5; n += 1.0; }
            var m = 0.0;
            var w = x;
            loop {
                m += 1.0;
                w = w * 0.5;
                continuing { break if w < 0.5; }
            }
            return n * 100.0 + m;
        }",
    ));
    assert_eq!(run_x(&s, [8.0, 3.0, 0.5, 16.0]), [405.0, 203.0, 1.0, 506.0]);
}

#[test]
fn functions_pointers_arrays_and_structs() {
    let s = shader(&wrap(
        "struct P { a: vec2<f32>, k: array<f32, 3> }
        fn bump(p: ptr<function, P>, i: i32) { (*p).k[i] += 1.0; (*p).a.y = 2.0; }
        fn f(x: f32, y: f32) -> f32 {
            var p = P(vec2<f32>(x, 0.0), array<f32, 3>(10.0, 20.0, 30.0));
            let i = i32(x);
            bump(&p, i);
            let arr = p.k;
            // A dynamic index into a value and into a variable, out of range clamped.
            return arr[i] + p.k[i + 5] + p.a.y * 1000.0;
        }",
    ));
    // x = 0: k = [11, 20, 30]: 11 + 30 + 2000; x = 1: 21 + 30; x = 2: 31 + 31; x = 3
    // (clamped to 2): 31 + 31.
    assert_eq!(
        run_x(&s, [0.0, 1.0, 2.0, 3.0]),
        [2041.0, 2051.0, 2062.0, 2062.0]
    );
}

#[test]
fn matrices_and_vectors() {
    let s = shader(&wrap(
        "fn f(x: f32, y: f32) -> f32 {
            let m = mat2x2<f32>(vec2<f32>(1.0, 2.0), vec2<f32>(3.0, 4.0));
            let v = m * vec2<f32>(x, 1.0);      // (x + 3, 2x + 4)
            let w = vec2<f32>(1.0, x) * m;      // (1 + 2x, 3 + 4x)
            let t = transpose(m)[0];            // (1, 3)
            let c = cross(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0)); // z
            return v.x + v.y * 10.0 + w.x * 100.0 + w.y * 1000.0 + t.y * 10000.0
                + c.z * 100000.0 + determinant(m) * 1000000.0;
        }",
    ));
    // det = -2.
    let e = |x: f32| {
        (x + 3.0)
            + (2.0 * x + 4.0) * 10.0
            + (1.0 + 2.0 * x) * 100.0
            + (3.0 + 4.0 * x) * 1000.0
            + 30000.0
            + 100000.0
            - 2000000.0
    };
    assert_eq!(
        run_x(&s, [0.0, 1.0, 2.0, 3.0]),
        [e(0.0), e(1.0), e(2.0), e(3.0)]
    );
}

#[test]
fn integer_semantics_of_wgsl() {
    // Division by zero gives the dividend, remainder by zero 0, shifts mask their count.
    let s = shader(&wrap(
        "fn f(x: f32, y: f32) -> f32 {
            let a = i32(x) - 2;          // -2, -1, 0, 1
            let z = i32(y);              // 0
            let d = (7 / z) + (7 % z) * 10;            // 7
            let sh = (1u << (u32(x) + 32u));          // 1 << x
            let neg = -7 / 2;                          // -3 (truncation)
            return f32(d) + f32(sh) * 10.0 + f32(neg) * 100.0 + f32(abs(a)) * 1000.0
                + f32(countOneBits(u32(x) + 6u)) * 10000.0;
        }",
    ));
    // countOneBits(6, 7, 8, 9) = 2, 3, 1, 2.
    assert_eq!(
        run_x(&s, [0.0, 1.0, 2.0, 3.0]),
        [
            7.0 + 10.0 - 300.0 + 2000.0 + 20000.0,
            7.0 + 20.0 - 300.0 + 1000.0 + 30000.0,
            7.0 + 40.0 - 300.0 + 0.0 + 10000.0,
            7.0 + 80.0 - 300.0 + 1000.0 + 20000.0
        ]
    );
}

#[test]
fn discard_keeps_the_lane_running_for_derivatives() {
    // Lanes 1 and 2 discard, then every lane takes dpdx: the discarded lanes' values
    // still feed their neighbours (x = [1, 3, 7, 15]: dpdx = [2, 2, 8, 8]).
    let s = shader(
        "@fragment
        fn main(@location(0) x: f32) -> @location(0) vec4<f32> {
            if x == 3.0 || x == 7.0 { discard; }
            return vec4<f32>(dpdx(x), x, 0.0, 1.0);
        }",
    );
    let (out, kept) = run(&s, [1.0, 3.0, 7.0, 15.0], [0.0; 4], LaneMask::ALL);
    assert_eq!(kept, LaneMask(0b1001));
    assert_eq!(out[0], [2.0, 2.0, 8.0, 8.0]);
}

#[test]
fn helper_lanes_run_and_their_values_feed_derivatives() {
    // Only lane 0 is covered: the helpers compute x and y (their own extrapolated
    // values), so lane 0 still gets both derivatives; the executor keeps every lane
    // (the rasterizer writes live lanes only).
    let s = shader(
        "@fragment
        fn main(@location(0) x: f32, @location(1) y: f32) -> @location(0) vec4<f32> {
            return vec4<f32>(dpdx(x * y), dpdy(x * y), x * y, 1.0);
        }",
    );
    let (out, kept) = run(
        &s,
        [1.0, 2.0, 1.0, 2.0],
        [1.0, 1.0, 3.0, 3.0],
        LaneMask(0b0001),
    );
    assert_eq!(kept, LaneMask::ALL);
    // x y = [1, 2, 3, 6].
    assert_eq!(out[2], [1.0, 2.0, 3.0, 6.0]);
    assert_eq!(out[0], [1.0, 1.0, 3.0, 3.0]);
    assert_eq!(out[1], [2.0, 4.0, 2.0, 4.0]);
}

#[test]
fn locals_are_initialised_at_every_call() {
    // `t` is only read (initialised once per machine); `acc` is written, so each call
    // starts from its initialiser again, and `z` from zero.
    let s = shader(&wrap(
        "fn g(i: i32) -> f32 {
            var t = array<f32, 4>(1.0, 10.0, 100.0, 1000.0);
            var acc = 5.0;
            var z: f32;
            acc += t[i];
            z += 1.0;
            return acc + z;
        }
        fn f(x: f32, y: f32) -> f32 {
            let i = i32(x);
            return g(i) + g(3 - i) * 10000.0;
        }",
    ));
    let e = |i: usize| {
        let t = [1.0, 10.0, 100.0, 1000.0];
        (6.0 + t[i]) + (6.0 + t[3 - i]) * 10000.0
    };
    assert_eq!(run_x(&s, [0.0, 1.0, 2.0, 3.0]), [e(0), e(1), e(2), e(3)]);
    // A second quad on the same machine: nothing carried over.
    assert_eq!(run_x(&s, [3.0, 2.0, 1.0, 0.0]), [e(3), e(2), e(1), e(0)]);
}

//! Bad input never panics: every mutation of a valid scene or OBJ gives a
//! scene or an error, deterministically.

use std::path::Path;

use quadraster::scene::{load_obj_from_str, Scene};

/// A small deterministic generator (SplitMix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const TOKENS: &[&str] = &[
    "0",
    "-1",
    "1e30",
    "nan",
    "inf",
    "\"",
    "[",
    "]",
    "=",
    "\n",
    "/",
    "-",
    "9001",
    "#",
    "f",
    "v",
    "shape",
    "mesh",
    "\"sphere\"",
    "[[objects]]",
    "[camera]",
    "kind",
    ",",
    "{",
    "}",
    "ü",
    "\r\n",
];

fn mutate(rng: &mut Rng, text: &str) -> String {
    let mut s: Vec<char> = text.chars().collect();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(s.len() + 1);
        match rng.below(3) {
            0 if !s.is_empty() => {
                let end = (at + 1 + rng.below(8)).min(s.len());
                s.drain(at.min(s.len() - 1)..end);
            }
            1 => {
                let t = TOKENS[rng.below(TOKENS.len())];
                for (k, c) in t.chars().enumerate() {
                    s.insert(at.min(s.len()) + k, c);
                }
            }
            _ if !s.is_empty() => {
                let i = at.min(s.len() - 1);
                s[i] = TOKENS[rng.below(TOKENS.len())].chars().next().unwrap();
            }
            _ => {}
        }
    }
    s.into_iter().collect()
}

#[test]
fn mutated_scenes_never_panic() {
    let mut rng = Rng(1);
    for name in ["default", "spheres", "teapot"] {
        let path = format!("scenes/{name}.toml");
        let text = std::fs::read_to_string(&path).unwrap();
        for _ in 0..300 {
            let m = mutate(&mut rng, &text);
            if let Err(e) = Scene::from_toml_str(&m, Path::new(&path)) {
                assert!(e.to_string().starts_with(&path), "{e}");
            }
        }
    }
}

#[test]
fn mutated_objs_never_panic() {
    let mut rng = Rng(2);
    let sources = [
        "tests/fixtures/sponza_concave.obj",
        "tests/fixtures/two_materials.obj",
    ];
    for path in sources {
        let text = std::fs::read_to_string(path).unwrap();
        for _ in 0..300 {
            let m = mutate(&mut rng, &text);
            match load_obj_from_str(&m, Path::new(path)) {
                Ok(parts) => {
                    for p in parts {
                        let n = p.mesh.positions.len();
                        assert!(p.mesh.indices.iter().all(|&i| (i as usize) < n));
                        assert!(p.mesh.normals.iter().all(|v| v.is_finite()));
                    }
                }
                Err(e) => assert!(e.to_string().starts_with(path), "{e}"),
            }
        }
    }
}

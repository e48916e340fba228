//! `quadraster inspect`: the quad holding a pixel, printed lane by lane.

use quadraster::Error;

use crate::args::{refuse_ignored, SceneArgs};

pub(crate) fn run_inspect(args: &SceneArgs, pixel: &str) -> Result<(), Error> {
    refuse_ignored(
        &[("--threads", args.threads.is_some())],
        "on inspect (it shades one quad)",
    )?;
    let quantity = args.quantity;
    let scene = args.load()?;
    let bad = || {
        Error::parameter(
            "--pixel",
            format!(
                "expected X,Y inside the {}x{} image, got \"{pixel}\"",
                scene.width, scene.height
            ),
        )
    };
    let (x, y) = pixel.split_once(',').ok_or_else(bad)?;
    let (x, y): (u32, u32) = (
        x.trim().parse().map_err(|_| bad())?,
        y.trim().parse().map_err(|_| bad())?,
    );
    if x >= scene.width || y >= scene.height {
        return Err(bad());
    }
    let ctx = quadraster::render::PreparedScene::with_shaders(&scene, &*crate::SHADERS)?;
    let report = quadraster::inspect::inspect_prepared(&ctx, x, y, quantity, args.cull())?;
    print!("{report}");
    Ok(())
}

//! Quality targets the method must meet at its defaults, on sample scenes built to probe one of
//! its blind spots each.

use lumatlas::sample::{self, SampleName};
use lumatlas::scene::{load, LoadOptions};
use lumatlas::{bake, Quiet, Scene, Settings};

/// The classroom sample, loaded (written to a file of its own per test, `name`, since the
/// tests run in parallel).
fn classroom(name: &str) -> Scene {
    let path = std::env::temp_dir().join(format!("lumatlas-{name}-{}.glb", std::process::id()));
    sample::write(&SampleName::Classroom, &path).unwrap();
    let scene = load(&path, &LoadOptions::default()).unwrap();
    std::fs::remove_file(&path).unwrap();
    scene
}

/// Issue 21's classroom: trough luminaires whose inner faces, 8 cm across, carry a ridge of
/// 20,000+ lux along their centre lines. Their short axis, under 30 stage-2 texels, was never
/// measured and so taken for exact: 54.7 dB, p99.9 3.3 levels, the housings' inner top faces
/// at 7 levels RMSE each (measured at e5b2868, `lumatlas bake classroom.glb -o OUT`).
#[test]
fn the_classroom_lamps_bake_as_well_as_the_room_around_them() {
    let scene = classroom("lamps");
    let baked = bake(&scene, &Settings::default(), &Quiet, &mut |_, _| Ok(())).unwrap();
    let error = &baked.error;
    assert!(error.p999 <= 6.0, "{error:?}");
    // Every housing face, the ridges included, within the threshold (2 levels) RMSE.
    let housing = scene
        .materials
        .iter()
        .position(|m| m.name.as_deref() == Some("Housing"))
        .unwrap();
    let mut faces = 0;
    for (chart, measured) in baked.charts.iter().zip(&error.charts) {
        if chart.material.0 as usize == housing && measured.points >= 100 {
            faces += 1;
            let rmse = measured.mse.sqrt();
            assert!(rmse < 2.0, "chart {:?}: {measured:?}", chart.id);
        }
    }
    assert!(faces >= 16, "{faces} housing faces measured");
}

/// Issue 21's closed loop, where the curves are known to be blind: with one sample per texel
/// (`--jitter 1`) stage 2 cannot measure its own error, and 7 of the classroom's lamp housing
/// faces were predicted at 0.0004 levels² and measured at 0.47–0.68 (at 3d9e9ce,
/// `lumatlas bake classroom.glb -o OUT --jitter 1`). In one atlas the allocation starved them:
/// 46.6 dB. The loop re-allocates them with the measured value (57.4 dB); the bake written is
/// the best it measured, and fewer charts than it re-allocated are still over their prediction.
#[test]
fn the_closed_loop_refines_the_charts_whose_curves_were_blind() {
    let scene = classroom("loop");
    let mut settings = Settings::default();
    settings.texture.jitter = 1;
    settings.atlas.atlases = 1;
    let baked = bake(&scene, &settings, &Quiet, &mut |_, _| Ok(())).unwrap();
    let report = baked.closed_loop.as_ref().unwrap();
    assert!(report.rounds >= 1, "{report:?}");
    assert!(report.charts_reallocated >= 6, "{report:?}");
    assert_eq!(report.psnr_db.len() as u32, report.rounds + 1);
    let best = report.psnr_db.iter().copied().fold(f64::MIN, f64::max);
    assert_eq!(report.psnr_db[report.kept], best, "{report:?}");
    assert!(
        report.psnr_db[report.kept] > report.psnr_db[0] + 6.0,
        "{report:?}"
    );
    assert!(report.p999[report.kept] <= report.p999[0], "{report:?}");
    assert_eq!(baked.error.psnr, best);
    // What is still over its prediction could not be given more texels.
    let allocation = baked.allocation.as_ref().unwrap();
    let left = lumatlas::allocate::underpredicted(&allocation.predicted_mse, &baked.error.charts);
    assert!(left.len() < report.charts_reallocated, "{left:?}");
}

/// Issue 23's mip bleeding: viewers build box-filtered mipmaps of an atlas, and at the room's
/// 2-texel gutters a level-3 texel averages a chart's edge with its neighbour's (the dotted
/// line under the README picture's ceiling). The meter measures the levels as viewers build
/// them; with `--mip-levels 3` the border points of levels 1–3 measure as well as the interior
/// (the level's own filtering error), without it they do not (the self-test of the meter).
#[test]
fn the_mip_safe_layout_leaves_no_border_worse_than_the_interior() {
    let scene = load(
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/samples/room.glb")),
        &LoadOptions::default(),
    )
    .unwrap();
    let levels = |mip_levels: u32| {
        let mut settings = Settings::default();
        settings.atlas.mip_levels = mip_levels;
        let baked = bake(&scene, &settings, &Quiet, &mut |_, _| Ok(())).unwrap();
        (baked.error.psnr, baked.error.mip_levels)
    };
    let (psnr_unsafe, unsafe_levels) = levels(0);
    let (psnr_safe, safe_levels) = levels(3);
    for level in &safe_levels[..3] {
        assert!(level.border_points > 1000, "{level:?}");
        assert!(
            level.border_psnr_db > level.interior_psnr_db - 1.0,
            "{level:?}"
        );
    }
    // Without it, level 3's borders bleed.
    let level3 = &unsafe_levels[2];
    assert!(
        level3.border_psnr_db < level3.interior_psnr_db - 10.0,
        "{level3:?}"
    );
    assert!(
        psnr_safe > psnr_unsafe - 0.1,
        "{psnr_safe} against {psnr_unsafe}"
    );
}

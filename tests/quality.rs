//! Quality targets the method must meet at its defaults, on sample scenes built to probe one of
//! its blind spots each.

use lumatlas::sample::{self, SampleName};
use lumatlas::scene::{load, LoadOptions};
use lumatlas::{bake, Quiet, Settings};

/// Issue 21's classroom: trough luminaires whose inner faces, 8 cm across, carry a ridge of
/// 20,000+ lux along their centre lines. Their short axis, under 30 stage-2 texels, was never
/// measured and so taken for exact: 54.7 dB, p99.9 3.3 levels, the housings' inner top faces
/// at 7 levels RMSE each (measured at e5b2868, `lumatlas bake classroom.glb -o OUT`).
#[test]
fn the_classroom_lamps_bake_as_well_as_the_room_around_them() {
    let path = std::env::temp_dir().join(format!("lumatlas-classroom-{}.glb", std::process::id()));
    sample::write(&SampleName::Classroom, &path).unwrap();
    let scene = load(&path, &LoadOptions::default()).unwrap();
    std::fs::remove_file(&path).unwrap();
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

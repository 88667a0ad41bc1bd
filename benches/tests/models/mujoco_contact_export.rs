//! The MJCF that `compare_peers` times against our full excavator step: it loads in MuJoCo
//! with the contact site (track shoes, ground plane, hopper, pole, boom/arm/bucket), and
//! the machine stands on its tracks while it follows our operated run.
//!
//! Needs `python3` with `mujoco` (`pip install -r benches/peers/requirements.txt`). Without
//! it the test says so and passes, unless `SIM_BENCH_REQUIRE_MUJOCO=1` makes it fail.

use sim_benches::{excavator_full_path, operated};
use sim_physics::model::Model;
use std::process::Command;

const CHECK: &str = r#"
import json, sys
import numpy as np
import mujoco
m = mujoco.MjModel.from_xml_path(sys.argv[1])
d = mujoco.MjData(m)
ctrl = np.fromfile(sys.argv[2], dtype="<f8").reshape(-1, m.nu)
names = [m.geom(i).name for i in range(m.ngeom)]
pairs = set()
for k in range(ctrl.shape[0]):
    d.ctrl[:] = ctrl[k]
    mujoco.mj_step(m, d)
    for c in d.contact[:d.ncon]:
        pairs.add("|".join(sorted([names[c.geom1], names[c.geom2]])))
print(json.dumps({
    "geoms": names,
    "contact_enabled": not (m.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_CONTACT)),
    "carriage_z": float(d.xpos[m.body("carriage").id][2]),
    "ncon": int(d.ncon),
    "pairs": sorted(pairs),
    "finite": bool(np.all(np.isfinite(d.qpos))),
}))
"#;

fn mujoco_available() -> bool {
    Command::new("python3")
        .args(["-c", "import mujoco"])
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn the_contact_mjcf_loads_in_mujoco_and_the_excavator_stands_on_its_tracks() {
    if !mujoco_available() {
        let msg = "python3 with mujoco not found (pip install -r benches/peers/requirements.txt)";
        assert!(
            std::env::var("SIM_BENCH_REQUIRE_MUJOCO").as_deref() != Ok("1"),
            "{msg}"
        );
        eprintln!("skipped: {msg}");
        return;
    }
    let model = Model::load(excavator_full_path()).unwrap_or_else(|e| panic!("{e}"));
    let export = operated::contact_mjcf(&model).expect("export");
    let run = operated::record(&model, 3000, 1000).expect("operated run");
    assert!(run.fault.is_none(), "{:?}", run.fault);
    let dir = std::env::temp_dir().join(format!("mujoco_contact_export_{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let (mjcf, ctrl) = (dir.join("excavator.xml"), dir.join("ctrl.f64"));
    std::fs::write(&mjcf, &export.xml).expect("write");
    operated::write_f64(&ctrl, &run.targets).expect("write");
    let out = Command::new("python3")
        .args(["-c", CHECK])
        .arg(&mjcf)
        .arg(&ctrl)
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "MuJoCo refused the MJCF: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(out.stdout.trim_ascii()).expect("one JSON line");
    let geoms: Vec<&str> = v["geoms"]
        .as_array()
        .expect("geoms")
        .iter()
        .filter_map(|g| g.as_str())
        .collect();
    for g in [
        "world.ground",
        "world.pole",
        "world.hopper/0",
        "world.hopper/9",
        "track_left.front",
        "track_left.rear",
        "track_right.front",
        "track_right.rear",
        "upper.collision0",
        "boom.collision0",
        "arm.collision0",
        "bucket.collision0",
    ] {
        assert!(geoms.contains(&g), "no geom '{g}' in {geoms:?}");
    }
    assert_eq!(v["contact_enabled"], true);
    assert_eq!(v["finite"], true);
    // Standing: the shoes' 0.4 m half height above the ground, within a few mm.
    let z = v["carriage_z"].as_f64().expect("z");
    assert!((0.39..0.41).contains(&z), "carriage at z = {z} m");
    assert!(v["ncon"].as_u64().expect("ncon") >= 4, "{v}");
    // Over these 3 s only the shoes touch, and only the ground.
    for p in v["pairs"].as_array().expect("pairs") {
        let p = p.as_str().unwrap_or("");
        assert!(
            p.starts_with("track_") && p.ends_with("|world.ground"),
            "unexpected contact {p}"
        );
    }
    let _ = std::fs::remove_dir_all(dir);
}

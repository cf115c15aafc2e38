//! Loading a mission config: an unreadable or invalid file is one error naming it.

use std::path::Path;

use app::cli::{LoadError, load_mission};

#[test]
fn configs_load_and_errors_name_the_file() {
    let good = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/urban.toml"));
    assert_eq!(load_mission(good).unwrap().uavs.len(), 5);
    let missing = Path::new("no/such/mission.toml");
    let e = load_mission(missing).unwrap_err();
    assert!(matches!(e, LoadError::Read { .. }));
    assert!(e.to_string().starts_with("no/such/mission.toml: cannot read the config: "), "{e}");
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let bad = dir.join(format!("app-cli-bad-{}.toml", std::process::id()));
    std::fs::write(&bad, "[mission]\nname = \"x\"\nbogus = 1\n").unwrap();
    let e = load_mission(&bad).unwrap_err().to_string();
    assert!(e.contains(&format!("{}:3:1", bad.display())) && e.contains("bogus"), "{e}");
    std::fs::remove_file(&bad).ok();
}

use fleet_common::scenario::Scenario;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut sc = Scenario::builtin(&args[1]).unwrap();
    for kv in &args[2..] {
        let text = kv.replace(';', "\n");
        let mut t = sc.to_toml();
        // crude override: append section-qualified keys via toml merge
        let patch: toml_patch::P = toml_patch::P(text);
        t = patch.apply(&t);
        sc = Scenario::from_toml(&t).unwrap();
    }
    let terrain = fleet_world::sim::load_terrain(&sc.terrain, std::path::Path::new(".")).unwrap();
    let out = std::path::PathBuf::from(format!("/tmp/qr-{}", args[1]));
    let s = fleet_tests::reference::run_reference(&sc, terrain, &out, &[], |_, _| {}).unwrap();
    println!("{}", serde_json::to_string_pretty(&s["tracking"]).unwrap());
    println!("{}", serde_json::to_string(&s["formation"]).unwrap());
    println!(
        "{} wall {}",
        serde_json::to_string(&s["smoothness"]).unwrap(),
        s["wall_time_s"]
    );
}
mod toml_patch {
    pub struct P(pub String);
    impl P {
        /// lines "section.key=value"
        pub fn apply(&self, base: &str) -> String {
            let mut doc: toml::Table = base.parse().unwrap();
            for line in self.0.lines() {
                let (k, v) = line.split_once('=').unwrap();
                let val: toml::Value =
                    format!("x = {v}").parse::<toml::Table>().unwrap()["x"].clone();
                let parts: Vec<&str> = k.trim().split('.').collect();
                if parts.len() == 1 {
                    doc.insert(parts[0].into(), val);
                } else {
                    doc[parts[0]]
                        .as_table_mut()
                        .unwrap()
                        .insert(parts[1].into(), val);
                }
            }
            toml::to_string(&doc).unwrap()
        }
    }
}

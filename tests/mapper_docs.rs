//! `docs/seed-mapping.md` lists every one of the 51 outputs once, with the role the code gives it.

use yanimoji::blendshape::Blendshape;
use yanimoji::mapper::profile::{role, Role};

#[test]
fn the_mapping_table_matches_the_code() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/seed-mapping.md")).unwrap();
    for shape in Blendshape::ALL {
        let prefix = format!("| `{}` |", shape.seed_name());
        let rows: Vec<&str> = doc.lines().filter(|l| l.starts_with(&prefix)).collect();
        assert_eq!(rows.len(), 1, "{shape}: {} rows", rows.len());
        let documented = rows[0].split('|').nth(2).unwrap().trim();
        let expected = match role(shape) {
            Role::Rule => "rule",
            Role::Bound => "bound",
            Role::Held => "held",
            Role::Extension => "ext.",
        };
        assert_eq!(documented, expected, "{shape}");
    }
}

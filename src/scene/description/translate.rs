//! A scene file moved in the world: every position (camera, target, lights, objects) shifted by
//! an offset in f64, the rest as written. The invariance tests render a shipped scene placed
//! 10⁴..10⁶ m from the world's origin against itself at the origin (`Scene::origin`).

use glam::DVec3;
use toml::{Table, Value};

use crate::scene::Camera;

/// `text` (a scene file) with every position moved by `offset`. Missing positions take their
/// defaults first (the camera's position and target, an object's origin), so the moved scene is
/// the same scene; a directional light has no position and stays as it is. Fails only where
/// `text` is not TOML or a position is not an array of three numbers (what loading would refuse).
pub fn translated(text: &str, offset: DVec3) -> Result<String, String> {
    let mut file: Table = text.parse().map_err(|e| format!("not a TOML scene file: {e}"))?;
    let d = Camera::default();
    let camera = table(file.entry("camera").or_insert_with(|| Value::Table(Table::new())), "camera")?;
    shift(camera, "position", d.position.as_dvec3(), offset)?;
    shift(camera, "target", d.target.as_dvec3(), offset)?;
    for key in ["lights", "objects"] {
        let Some(list) = file.get_mut(key) else { continue };
        let Value::Array(items) = list else { return Err(format!("`{key}` is not an array of tables")) };
        for item in items {
            let item = table(item, key)?;
            // An object without a position is at the origin; a light without one is directional.
            if key == "objects" || item.contains_key("position") {
                shift(item, "position", DVec3::ZERO, offset)?;
            }
        }
    }
    Ok(file.to_string())
}

fn table<'a>(v: &'a mut Value, what: &str) -> Result<&'a mut Table, String> {
    match v {
        Value::Table(t) => Ok(t),
        _ => Err(format!("`{what}` is not a table")),
    }
}

/// `t[key]` (or `default` where it is missing) plus `offset`.
fn shift(t: &mut Table, key: &str, default: DVec3, offset: DVec3) -> Result<(), String> {
    let p = match t.get(key) {
        None => default,
        Some(Value::Array(a)) if a.len() == 3 => {
            let mut p = [0.0; 3];
            for (slot, v) in p.iter_mut().zip(a) {
                *slot = match v {
                    Value::Float(f) => *f,
                    Value::Integer(i) => *i as f64,
                    _ => return Err(format!("`{key}` holds a value that is not a number")),
                };
            }
            DVec3::from_array(p)
        }
        Some(_) => return Err(format!("`{key}` is not an array of 3 numbers")),
    };
    let moved = (p + offset).to_array().map(Value::Float);
    t.insert(key.to_string(), Value::Array(moved.into()));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use crate::scene::description::{DiskFiles, load_scene_str};
    use std::path::Path;

    const SCENE: &str = "[camera]\nposition = [1, 2, 3]\n\n[[lights]]\ntype = \"point\"\nposition = [0, 3, 0]\n\n\
        [[lights]]\ntype = \"directional\"\ndirection = [0, -1, 0]\n\n[[objects]]\nprimitive = \"cube\"\n\n\
        [[objects]]\nprimitive = \"sphere\"\nposition = [2, 0.5, -1]\n";

    // If this fails, a position kept its place or one without a position was not given its
    // default before the move: the moved scene would not be the same scene.
    #[test]
    fn every_position_moves_and_the_rest_stays() {
        let offset = DVec3::new(1e6 + 0.25, -3.0, 1e5);
        let text = translated(SCENE, offset).expect("translates");
        let file: Table = text.parse().expect("TOML");
        let at =
            |v: &Value| v.as_array().expect("array").iter().map(|x| x.as_float().expect("float")).collect::<Vec<_>>();
        assert_eq!(at(&file["camera"]["position"]), vec![1e6 + 1.25, -1.0, 1e5 + 3.0]);
        assert_eq!(at(&file["camera"]["target"]), offset.to_array().to_vec());
        assert_eq!(at(&file["lights"][0]["position"]), vec![1e6 + 0.25, 0.0, 1e5]);
        assert!(file["lights"][1].get("position").is_none(), "a directional light gets no position");
        assert_eq!(at(&file["objects"][0]["position"]), offset.to_array().to_vec());
        assert_eq!(at(&file["objects"][1]["position"]), vec![1e6 + 2.25, -2.5, 1e5 - 1.0]);
    }

    // If this fails, positions are rounded to f32 before they are made relative to the scene's
    // origin: a sphere 10⁶ m out would land up to 3 cm from where the file puts it.
    #[test]
    fn a_scene_far_from_the_origin_loads_as_at_the_origin() {
        let near = load_scene_str(SCENE, Path::new("near.toml"), &DiskFiles).expect("loads");
        let offset = DVec3::new(1e6 + 0.3, 7.1, -1e6 - 0.7);
        let far_text = translated(SCENE, offset).expect("translates");
        let far = load_scene_str(&far_text, Path::new("far.toml"), &DiskFiles).expect("loads");
        assert_eq!(near.origin, DVec3::ZERO);
        assert_eq!(far.origin, DVec3::new(7813.0 * 128.0, 0.0, -7812.0 * 128.0), "the grid point nearest the camera");
        let moved = (far.origin - near.origin - offset).as_vec3();
        assert!((far.camera.position + moved - near.camera.position).length() < 1e-4);
        for (a, b) in near.objects.iter().zip(&far.objects) {
            let d = b.transform.w_axis.truncate() + moved - a.transform.w_axis.truncate();
            assert!(d.length() < 1e-4, "object moved by {d}");
        }
        let pos = |s: &Scene| match s.lights[0].kind {
            crate::scene::LightKind::Point { position } => position,
            _ => unreachable!("the first light is a point light"),
        };
        assert!((pos(&far) + moved - pos(&near)).length() < 1e-4);
    }
}

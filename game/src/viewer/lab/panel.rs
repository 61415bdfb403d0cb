//! The lighting lab's widget tree: what the panel shows and the commands its widgets give.
//!
//! The panel only shows values and turns a changed widget into a [`Command::Set`] or a
//! [`Command::Save`]; `app` applies them through the engine's edit functions
//! (`engine::assets::scene_file::edit`), the same ones a script's `set` line reaches, so the
//! checks are the scene loader's and a refused value never lands (the widget shows the kept
//! value on the next frame, and the panel the reason). The values shown are read from the
//! parsed scene file, which the edits keep equal to the World.

use std::path::PathBuf;

use bevy_ecs::prelude::*;
use engine::assets::scene_file::edit::{
    self, AnimationParam, Edit, LightParam, MaterialParam, ObjectParam, as_phong,
};
use engine::assets::scene_file::{FileEntities, LightDef, LightKindDef, PhongDef, SceneFile};
use engine::lighting::ShadingMode;
use engine::scene::{Name, SpecularModel};

use super::{Document, ModelMotion};
use crate::viewer::keys::Command;

/// What the panel remembers between frames.
pub struct Panel {
    /// The file entity whose material, shading and transform the panel shows.
    pub selected: Option<String>,
    /// The last refusal or save, for the panel's foot.
    pub message: Option<(String, bool)>,
    save_path: String,
    /// Saving over the file the scene came from waits for a second click.
    confirm_overwrite: bool,
}

impl Default for Panel {
    fn default() -> Self {
        Self {
            selected: None,
            message: None,
            save_path: "scene-edited.ron".into(),
            confirm_overwrite: false,
        }
    }
}

impl Panel {
    /// The selection, from a clicked entity: it or its nearest ancestor that is one of the
    /// file's entities (a model's part selects the model).
    pub fn select(&mut self, world: &World, document: Option<&Document>, entity: Entity) {
        let (Some(_), Some(file)) = (document, world.get_resource::<FileEntities>()) else {
            return;
        };
        let mut current = Some(entity);
        while let Some(e) = current {
            if let Some(name) = world.get::<Name>(e)
                && file.0.get(&name.0) == Some(&e)
            {
                self.selected = Some(name.0.clone());
                return;
            }
            current = world.get::<ChildOf>(e).map(|c| c.parent());
        }
    }

    /// The panel's widgets for this frame; the commands they gave go to `out`.
    pub fn contents(
        &mut self,
        ui: &mut egui::Ui,
        document: Option<&Document>,
        readout: Option<&[(String, [u8; 4])]>,
        motion: &[ModelMotion],
        out: &mut Vec<Command>,
    ) {
        ui.heading("Lighting lab");
        if let Some(lines) = readout {
            egui::CollapsingHeader::new("Inspector (the clicked pixel)")
                .default_open(true)
                .show(ui, |ui| {
                    for (line, [r, g, b, _]) in lines {
                        ui.label(
                            egui::RichText::new(line.trim_end())
                                .monospace()
                                .size(10.0)
                                .color(egui::Color32::from_rgb(*r, *g, *b)),
                        );
                    }
                });
        }
        let Some(document) = document else {
            ui.label("This scene has no scene file (a demo, a glTF model or a built-in scene made in code): nothing to edit. Open a .ron scene.");
            return;
        };
        let scene = &document.scene;
        let mut set = |edit: Edit| {
            out.push(Command::Set { edit, at: None });
        };
        ui.label(match &document.path {
            Some(p) => p.display().to_string(),
            None => "the embedded default scene".into(),
        });

        ui.separator();
        ui.horizontal(|ui| {
            ui.label("ambient Ia");
            let mut ia = [scene.ambient.0.0, scene.ambient.1.0, scene.ambient.2.0];
            if rgb(ui, &mut ia) {
                set(Edit::Ambient(ia.map(f64::from)));
            }
        });

        ui.separator();
        ui.strong("Object");
        let objects: Vec<&str> = scene
            .entities
            .iter()
            .filter(|e| e.mesh.is_some() || e.model.is_some())
            .map(|e| e.name.as_str())
            .collect();
        egui::ComboBox::from_id_salt("object")
            .selected_text(self.selected.as_deref().unwrap_or("(click one, or pick)"))
            .show_ui(ui, |ui| {
                for name in &objects {
                    if ui
                        .selectable_label(self.selected.as_deref() == Some(name), *name)
                        .clicked()
                    {
                        self.selected = Some(name.to_string());
                    }
                }
            });
        if let Some(def) = self
            .selected
            .as_deref()
            .and_then(|n| scene.entities.iter().find(|e| e.name == n))
        {
            let name = def.name.clone();
            match edit::material_key(scene, &name) {
                Ok(key) => material_ui(ui, scene, &key, &mut set),
                Err(e) => {
                    ui.label(e.to_string());
                }
            }
            let object = |param| Edit::Object {
                name: name.clone(),
                param,
            };
            ui.horizontal(|ui| {
                ui.label("shading");
                let mut shading = def.shading;
                let before = shading;
                // No override: the camera's path, or auto shading's choice where the scene's
                // settings turn it on (the file has no per-object auto).
                ui.radio_value(&mut shading, None, "camera's");
                for mode in ShadingMode::ALL {
                    ui.radio_value(&mut shading, Some(mode), mode.name());
                }
                if shading != before {
                    set(object(ObjectParam::Shading(shading)));
                }
            });
            let t = &def.transform;
            let mut v = [t.translation.0.0, t.translation.1.0, t.translation.2.0];
            if vector(ui, "position", &mut v, 0.05) {
                set(object(ObjectParam::Translation(v)));
            }
            let mut r = [t.rotation.0.0, t.rotation.1.0, t.rotation.2.0];
            let label = if t.look_at.is_some() {
                "rotation° (replaces look_at)"
            } else {
                "rotation°"
            };
            if vector(ui, label, &mut r, 1.0) {
                set(object(ObjectParam::RotationDegrees(r)));
            }
            let mut s = [t.scale.0.0, t.scale.1.0, t.scale.2.0];
            if vector(ui, "scale", &mut s, 0.01) {
                set(object(ObjectParam::Scale(s)));
            }
            if let Some(m) = motion.iter().find(|m| m.name == name) {
                let animation = |p| object(ObjectParam::Animation(p));
                ui.horizontal(|ui| {
                    ui.label("clip");
                    let shown = m.clips.get(m.clip).map_or("?", |c| c.0.as_str());
                    egui::ComboBox::from_id_salt("clip")
                        .selected_text(shown)
                        .show_ui(ui, |ui| {
                            for (i, (clip, duration)) in m.clips.iter().enumerate() {
                                let label = format!("{clip} ({duration:.2} s)");
                                if ui.selectable_label(i == m.clip, label).clicked() && i != m.clip
                                {
                                    set(animation(AnimationParam::Clip(clip.clone())));
                                }
                            }
                        });
                    let mut playing = m.playing;
                    if ui.checkbox(&mut playing, "playing").changed() {
                        set(animation(AnimationParam::Playing(playing)));
                    }
                });
                let duration = m.clips.get(m.clip).map_or(0.0, |c| c.1);
                let mut time = m.time;
                let slider =
                    egui::Slider::new(&mut time, 0.0..=duration.max(1e-3)).text("time (s)");
                if ui.add(slider).changed() {
                    set(animation(AnimationParam::Time(time)));
                }
                let mut speed = m.speed;
                ui.horizontal(|ui| {
                    ui.label("speed");
                    if ui
                        .add(egui::DragValue::new(&mut speed).speed(0.05))
                        .changed()
                    {
                        set(animation(AnimationParam::Speed(speed)));
                    }
                });
            }
        }

        ui.separator();
        ui.strong("Lights");
        for def in scene.entities.iter().filter(|e| e.light.is_some()) {
            let light = def.light.as_ref().expect("filtered");
            let name = def.name.clone();
            egui::CollapsingHeader::new(format!("{} ({})", name, kind(light)))
                .default_open(true)
                .show(ui, |ui| {
                    light_ui(ui, light, &mut |param| {
                        set(Edit::Light {
                            name: name.clone(),
                            param,
                        })
                    })
                });
        }

        ui.separator();
        ui.strong("Save");
        if let Some(path) = &document.path {
            if self.confirm_overwrite {
                ui.label(format!("Overwrite {}?", path.display()));
                ui.horizontal(|ui| {
                    if ui.button("Yes, overwrite").clicked() {
                        out.push(Command::Save {
                            path: path.clone(),
                            at: None,
                        });
                        self.confirm_overwrite = false;
                    }
                    if ui.button("No").clicked() {
                        self.confirm_overwrite = false;
                    }
                });
            } else if ui.button(format!("Save to {}", path.display())).clicked() {
                self.confirm_overwrite = true;
            }
        }
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.save_path).desired_width(200.0));
            if ui.button("Save as").clicked() && !self.save_path.trim().is_empty() {
                out.push(Command::Save {
                    path: PathBuf::from(self.save_path.trim()),
                    at: None,
                });
            }
        });
        if let Some((message, error)) = &self.message {
            let colour = if *error {
                egui::Color32::from_rgb(255, 110, 100)
            } else {
                egui::Color32::from_rgb(140, 220, 140)
            };
            ui.colored_label(colour, message);
        }
    }
}

fn kind(light: &LightDef) -> &'static str {
    light.kind.name()
}

/// Three drag values; whether one changed.
fn rgb(ui: &mut egui::Ui, c: &mut [f32; 3]) -> bool {
    let mut changed = false;
    for v in c.iter_mut() {
        changed |= ui
            .add(egui::DragValue::new(v).speed(0.005).range(0.0..=f32::MAX))
            .changed();
    }
    changed
}

fn vector(ui: &mut egui::Ui, label: &str, v: &mut [f64; 3], speed: f64) -> bool {
    ui.horizontal(|ui| {
        ui.label(label);
        let mut changed = false;
        for x in v.iter_mut() {
            changed |= ui.add(egui::DragValue::new(x).speed(speed)).changed();
        }
        changed
    })
    .inner
}

fn material_ui(ui: &mut egui::Ui, scene: &SceneFile, key: &str, set: &mut impl FnMut(Edit)) {
    let users = scene
        .entities
        .iter()
        .filter(|e| {
            e.material.as_deref() == Some(key)
                || e.model.as_ref().and_then(|m| m.material.as_deref()) == Some(key)
        })
        .count();
    ui.label(format!(
        "material \"{key}\"{}",
        if users > 1 {
            format!(" (shared by {users} objects)")
        } else {
            String::new()
        }
    ));
    let PhongDef {
        ka,
        kd,
        ks,
        shininess,
        opacity,
        specular,
        two_sided,
        optics,
        ..
    } = as_phong(&scene.materials[key]);
    let material = |param| Edit::Material {
        name: key.to_string(),
        param,
    };
    egui::Grid::new("material").num_columns(2).show(ui, |ui| {
        for (label, c, make) in [
            ("ka", ka, MaterialParam::Ka as fn([f64; 3]) -> MaterialParam),
            ("kd", kd, MaterialParam::Kd),
            ("ks", ks, MaterialParam::Ks),
        ] {
            ui.label(label);
            let mut rgb = [c.0.0, c.1.0, c.2.0];
            if ui.color_edit_button_rgb(&mut rgb).changed() {
                set(material(make(rgb.map(f64::from))));
            }
            ui.end_row();
        }
        ui.label("shininess n");
        let mut n = shininess.0.max(1.0);
        if ui
            .add(egui::Slider::new(&mut n, 1.0..=1e4).logarithmic(true))
            .changed()
        {
            set(material(MaterialParam::Shininess(n as f64)));
        }
        ui.end_row();
        ui.label("opacity");
        let mut o = opacity.0;
        if ui.add(egui::Slider::new(&mut o, 0.0..=1.0)).changed() {
            set(material(MaterialParam::Opacity(o as f64)));
        }
        ui.end_row();
        ui.label("highlight");
        ui.horizontal(|ui| {
            let mut s = specular;
            ui.radio_value(&mut s, SpecularModel::Phong, "Phong");
            ui.radio_value(&mut s, SpecularModel::BlinnPhong, "Blinn–Phong");
            if s != specular {
                set(material(MaterialParam::Specular(s)));
            }
        });
        ui.end_row();
        ui.label("");
        let mut two = two_sided;
        if ui.checkbox(&mut two, "two-sided").changed() {
            set(material(MaterialParam::TwoSided(two)));
        }
        ui.end_row();
        for (label, value, make) in [
            (
                "mirror kr",
                optics.kr.0,
                MaterialParam::Kr as fn(f64) -> MaterialParam,
            ),
            ("transmission kt", optics.kt.0, MaterialParam::Kt),
        ] {
            ui.label(label);
            let mut v = value;
            if ui.add(egui::Slider::new(&mut v, 0.0..=1.0)).changed() {
                set(material(make(v as f64)));
            }
            ui.end_row();
        }
        ui.label("index of refraction");
        let mut ior = optics.ior.0;
        // Not clamped: a file's index outside the slider's range is kept until dragged.
        let slider = egui::Slider::new(&mut ior, 1.0..=3.0).clamping(egui::SliderClamping::Never);
        if ui.add(slider).changed() {
            set(material(MaterialParam::Ior(ior as f64)));
        }
        ui.end_row();
        ui.label("");
        let mut fresnel = optics.fresnel;
        if ui.checkbox(&mut fresnel, "Fresnel (Schlick)").changed() {
            set(material(MaterialParam::Fresnel(fresnel)));
        }
        ui.end_row();
    });
}

fn light_ui(ui: &mut egui::Ui, light: &LightDef, set: &mut impl FnMut(LightParam)) {
    let common = &light.common;
    let (colour, intensity, shadows, enabled) = (
        common.colour,
        common.intensity,
        common.shadows,
        common.enabled,
    );
    ui.horizontal(|ui| {
        let mut on = enabled;
        if ui.checkbox(&mut on, "on").changed() {
            set(LightParam::Enabled(on));
        }
        let mut s = shadows;
        if ui.checkbox(&mut s, "shadows").changed() {
            set(LightParam::Shadows(s));
        }
        let mut c = [colour.0.0, colour.1.0, colour.2.0];
        if ui.color_edit_button_rgb(&mut c).changed() {
            set(LightParam::Colour(c.map(f64::from)));
        }
        let mut i = intensity.0;
        if ui
            .add(
                egui::DragValue::new(&mut i)
                    .speed(0.02)
                    .range(0.0..=1e6)
                    .prefix("I "),
            )
            .changed()
        {
            set(LightParam::Intensity(i as f64));
        }
    });
    let (attenuation, range) = light
        .kind
        .falloff()
        .map_or((None, None), |f| (Some(f.attenuation.0), Some(f.range)));
    if let Some(a) = attenuation {
        ui.horizontal(|ui| {
            ui.label("f_att 1/(a0 + a1 d + a2 d²)");
        });
        ui.horizontal(|ui| {
            for (k, v) in [a.a0, a.a1, a.a2].into_iter().enumerate() {
                let mut v = v;
                if ui
                    .add(
                        egui::DragValue::new(&mut v)
                            .speed(0.01)
                            .range(0.0..=1e6)
                            .prefix(format!("a{k} ")),
                    )
                    .changed()
                {
                    set(LightParam::Attenuation(k, v as f64));
                }
            }
        });
    }
    if let Some(range) = range {
        optional_value(
            ui,
            "range",
            range.map(|r| r.0),
            10.0,
            0.001..=1e6,
            &mut |r| set(LightParam::Range(r)),
        );
    }
    match &light.kind {
        LightKindDef::Spot {
            cone_degrees,
            exponent,
            ..
        } => {
            let mut c = cone_degrees.0;
            if ui
                .add(egui::Slider::new(&mut c, 0.1..=90.0).text("cone θc°"))
                .changed()
            {
                set(LightParam::ConeDegrees(Some(c as f64)));
            }
            let mut e = exponent.map_or(engine::scene::SpotLight::default().exponent, |e| e.0);
            if ui
                .add(
                    egui::Slider::new(&mut e, 0.0..=256.0)
                        .logarithmic(true)
                        .text("exponent αc"),
                )
                .changed()
            {
                set(LightParam::Exponent(e as f64));
            }
        }
        LightKindDef::Warn {
            concentration,
            cone_degrees,
            flaps,
            ..
        } => {
            let mut p = concentration.0;
            if ui
                .add(
                    egui::Slider::new(&mut p, 0.0..=256.0)
                        .logarithmic(true)
                        .text("concentration p"),
                )
                .changed()
            {
                set(LightParam::Concentration(p as f64));
            }
            optional_value(
                ui,
                "cone θc°",
                cone_degrees.map(|c| c.0),
                45.0,
                0.1..=90.0,
                &mut |c| set(LightParam::ConeDegrees(c)),
            );
            for (axis, (lo, hi)) in [flaps.x, flaps.y, flaps.z].into_iter().enumerate() {
                for (max, bound) in [(false, lo), (true, hi)] {
                    let label = format!(
                        "flap {} {}",
                        ["x", "y", "z"][axis],
                        if max { "max" } else { "min" }
                    );
                    let default = if max { 1.0 } else { -1.0 };
                    optional_value(
                        ui,
                        &label,
                        bound.map(|b| b.0 as f32),
                        default,
                        -1e6..=1e6,
                        &mut |value| set(LightParam::Flap { axis, max, value }),
                    );
                }
            }
        }
        _ => {}
    }
}

/// A checkbox (has a value) and the value; `set` with the new optional value.
fn optional_value(
    ui: &mut egui::Ui,
    label: &str,
    value: Option<f32>,
    default: f32,
    range: std::ops::RangeInclusive<f32>,
    set: &mut impl FnMut(Option<f64>),
) {
    ui.horizontal(|ui| {
        let mut on = value.is_some();
        if ui.checkbox(&mut on, label).changed() {
            set(on.then_some(default as f64));
        }
        if let Some(mut v) = value
            && ui
                .add(egui::DragValue::new(&mut v).speed(0.05).range(range))
                .changed()
        {
            set(Some(v as f64));
        }
    });
}

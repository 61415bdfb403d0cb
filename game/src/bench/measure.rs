//! Measuring a scene: its cells timed in interleaved rounds, their error against the
//! reference, the shadow and MSAA rows.

use std::time::Duration;

use anyhow::{Context, Result};
use bevy_ecs::world::World;
use engine::metrics::{Masks, compare_antialiased, compare_linear, shadow_comparison};
use engine::render::ClusterMode;
use engine::render::{FrameEnd, FrameRequest, OutputFormat, RenderSettings, Renderer};
use engine::scene::{LightCulling, Msaa, ShadowSettings};

use crate::bench::matrix::{Config, Matrix, shadow_configs};
use crate::bench::schema::*;
use crate::bench::workloads::*;

/// One configuration's measured frames.
#[derive(Default)]
pub(crate) struct Samples {
    pub(crate) gpu: Vec<Duration>,
    pub(crate) wall: Vec<Duration>,
    pub(crate) systems: Vec<Duration>,
    pub(crate) cpu: Vec<Duration>,
    pub(crate) stats: engine::render::FrameStats,
}

pub(crate) struct Bench<'a> {
    pub(crate) renderer: &'a mut Renderer,
    pub(crate) matrix: &'a Matrix,
    pub(crate) bar: indicatif::ProgressBar,
}

impl Bench<'_> {
    /// Renders `world` with each configuration, `warmup` frames each, then `frames` rounds
    /// of one frame per configuration in turn, and summarises each configuration's frames.
    /// Interleaving spreads the machine's drift (other load, clocks) over every
    /// configuration alike, so their ratios hold even when absolute times wander.
    pub(crate) fn time(&mut self, scene: &mut Scene, configs: &[Config]) -> Result<Vec<Cell>> {
        let (size, world) = (self.matrix.size, &mut scene.world);
        let renderer = &mut *self.renderer;
        let saved = renderer.settings;
        let apply = |renderer: &mut Renderer, world: &mut World, config: &Config| {
            renderer.settings = RenderSettings {
                instancing: config.instancing,
                msaa_override: config.msaa,
                clusters: config.clusters,
                probes_every_frame: config.probes_every_frame,
                ..saved
            };
            config.mode.apply(renderer, world)?;
            if world.get_resource::<LightCulling>().map(|c| c.0) != Some(config.light_culling) {
                world.insert_resource(LightCulling(config.light_culling));
            }
            if let Some(shadows) = config.shadows
                && world.get_resource::<ShadowSettings>() != Some(&shadows)
            {
                world.insert_resource(shadows);
            }
            Ok::<(), anyhow::Error>(())
        };
        let timed = |config: &Config| {
            FrameRequest::new(size, OutputFormat::Srgb8, FrameEnd::Waited)
                .showing(config.mode.content())
        };
        let step = |world: &mut World, config: &Config| {
            if config.animate {
                engine::scene::advance_players(world, 1.0 / 60.0);
            }
        };
        for config in configs {
            apply(renderer, world, config)?;
            for _ in 0..self.matrix.warmup {
                step(world, config);
                renderer.render_request(world, &timed(config))?;
            }
        }
        let mut samples: Vec<Samples> = configs.iter().map(|_| Samples::default()).collect();
        for _ in 0..self.matrix.frames {
            for (config, samples) in configs.iter().zip(&mut samples) {
                apply(renderer, world, config)?;
                step(world, config);
                let t = renderer.render_request(world, &timed(config))?.timing;
                samples.gpu.extend(t.gpu);
                samples.wall.push(t.total);
                samples.systems.push(t.systems);
                samples.cpu.push(t.cpu.saturating_sub(t.systems));
                samples.stats = renderer.stats;
            }
        }
        renderer.settings = saved;
        Ok(configs
            .iter()
            .zip(samples)
            .map(|(config, samples)| {
                let stats = samples.stats;
                Cell {
                    group: scene.group.into(),
                    scene: scene.label.clone(),
                    n: scene.n,
                    k: scene.k,
                    segments: scene.segments,
                    shininess: scene.shininess,
                    mode: config.mode,
                    variant: config.variant.clone(),
                    width: size.x,
                    height: size.y,
                    frames: self.matrix.frames,
                    gpu: (samples.gpu.len() == samples.wall.len())
                        .then(|| Percentiles::of(samples.gpu)),
                    wall: Percentiles::of(samples.wall),
                    systems_median_ms: Percentiles::of(samples.systems).median_ms,
                    record_median_ms: Percentiles::of(samples.cpu).median_ms,
                    draws: stats.draws,
                    objects: stats.objects,
                    triangles: stats.triangles,
                    lights: stats.lights,
                    lights_evaluated: stats.lights_evaluated,
                    overdraw: None,
                    fragment_lights: None,
                    cluster_lights: (stats.cluster_lights_max > 0)
                        .then_some((stats.cluster_lights_mean, stats.cluster_lights_max)),
                    floor_ratio: None,
                    error: None,
                    auto: stats.auto,
                    shadow: config.shadows.map(|s| ShadowCell {
                        on: s.force != Some(false),
                        map_size: s.quality.map_size,
                        cascades: s.quality.cascades,
                        filter: s.quality.filter.name().into(),
                        maps_drawn: stats.shadow_maps_drawn,
                        maps: stats.shadow_maps,
                        off_ratio: 0.0,
                        figures: None,
                    }),
                    msaa: None,
                }
            })
            .collect())
    }

    /// Every mode on `scene`, each with its error against the f64 Phong reference and its
    /// ratio to the floor.
    pub(crate) fn modes(&mut self, mut scene: Scene) -> Result<Vec<Cell>> {
        self.bar.set_message(scene.label.clone());
        let size = self.matrix.size;
        BenchMode::Phong.apply(self.renderer, &mut scene.world)?;
        let reference = engine::reference::render_reference(&mut scene.world, size)
            .with_context(|| format!("{}: the reference", scene.label))?;
        let masks = Masks::from_reference(&reference);
        let overdraw = engine::reference::overdraw::count_overdraw(&mut scene.world, size)?;
        let mut configs: Vec<Config> = self.matrix.modes.iter().map(|&m| Config::mode(m)).collect();
        if self.matrix.modes.contains(&BenchMode::Phong) {
            configs.push(Config::clusters(ClusterMode::Off));
            configs.push(Config::clusters(ClusterMode::On));
        }
        let mut cells = self.time(&mut scene, &configs)?;
        for (cell, config) in cells.iter_mut().zip(&configs) {
            if cell.mode != BenchMode::Floor {
                let saved = self.renderer.settings;
                cell.mode.apply(self.renderer, &mut scene.world)?;
                self.renderer.settings.clusters = config.clusters;
                let linear = self.renderer.render_linear(&mut scene.world, size);
                self.renderer.settings = saved;
                let linear = linear?;
                let counted = engine::reference::overdraw::count_fragment_lights(
                    &mut scene.world,
                    size,
                    self.renderer.cluster_lists(),
                )?;
                cell.fragment_lights = Some(counted).filter(|f| f.fragments > 0);
                let c = compare_linear(&linear, &reference, &masks);
                cell.error = Some(ErrorFigures::of(&c));
            }
        }
        for cell in &mut cells {
            cell.overdraw = Some(overdraw);
        }
        debug_assert_eq!(
            cells[0].mode,
            BenchMode::Floor,
            "the floor is measured first"
        );
        let floor = cells[0].frame().median_ms;
        for cell in &mut cells {
            cell.floor_ratio = Some(cell.frame().median_ms / floor);
        }
        self.bar.inc(1);
        Ok(cells)
    }

    /// The animated rows of `scene`: each mode with the clocks moving ("playing") and standing
    /// still ("still", the same poses without the sampling, posing and upload).
    pub(crate) fn animated(&mut self, mut scene: Scene) -> Result<Vec<Cell>> {
        self.bar.set_message(scene.label.clone());
        let mut configs = Vec::new();
        for &mode in &self.matrix.modes {
            if mode == BenchMode::Floor {
                continue;
            }
            configs.push(Config {
                animate: true,
                ..Config::mode(mode).variant("playing")
            });
            configs.push(Config::mode(mode).variant("still"));
        }
        let cells = self.time(&mut scene, &configs)?;
        self.bar.inc(1);
        Ok(cells)
    }

    /// The shadow rows of `scene` (Phong): frame time with shadows off and at each setting,
    /// timed one after another as [`Bench::time`] does (so every setting but "nothing moved"
    /// draws its maps each frame), each with its colour error against the reference's exact
    /// shadows and the first shadow-casting light's shadow figures.
    pub(crate) fn shadows(&mut self, mut scene: Scene, directional: bool) -> Result<Vec<Cell>> {
        self.bar.set_message(scene.label.clone());
        let size = self.matrix.size;
        let quick = self.matrix.frames < 10;
        let configs = shadow_configs(directional, quick);
        BenchMode::Phong.apply(self.renderer, &mut scene.world)?;
        scene.world.insert_resource(ShadowSettings::default());
        let reference = engine::reference::render_reference(&mut scene.world, size)
            .with_context(|| format!("{}: the reference", scene.label))?;
        let masks = Masks::from_reference(&reference);
        // "Nothing moved" follows "defaults" in each round, so its frame finds every map in
        // the cache.
        let mut cells = self.time(&mut scene, &configs)?;
        let off = cells[0].wall.median_ms;
        for (cell, config) in cells.iter_mut().zip(&configs) {
            let shadows = config.shadows.expect("shadow rows set shadows");
            scene.world.insert_resource(shadows);
            let linear = self.renderer.render_linear(&mut scene.world, size)?;
            let c = compare_linear(&linear, &reference, &masks);
            cell.error = Some(ErrorFigures::of(&c));
            let shown = self.renderer.render_visibility(&mut scene.world, size)?;
            let figures = shadow_comparison(&shown, &reference)?;
            if let Some(s) = cell.shadow.as_mut() {
                s.off_ratio = cell.wall.median_ms / off;
                s.figures = figures.first().copied().map(ShadowFigureCell::from);
            }
        }
        self.bar.inc(1);
        Ok(cells)
    }

    /// The MSAA rows of `scene` (Phong): frame time at each sample count the adapter has,
    /// with the edge pixels' error against the 4×4 supersampled reference and the interior's
    /// against the one-sample reference.
    pub(crate) fn msaa(&mut self, mut scene: Scene) -> Result<Vec<Cell>> {
        self.bar.set_message(scene.label.clone());
        let size = self.matrix.size;
        scene.group = "msaa";
        BenchMode::Phong.apply(self.renderer, &mut scene.world)?;
        let reference = engine::reference::render_reference(&mut scene.world, size)
            .with_context(|| format!("{}: the reference", scene.label))?;
        let supersampled =
            engine::reference::render_reference_supersampled(&mut scene.world, size, 4)
                .with_context(|| format!("{}: the supersampled reference", scene.label))?;
        let configs: Vec<Config> = self
            .renderer
            .msaa_counts(engine::render::OutputFormat::Srgb8)
            .into_iter()
            .map(|n| Config {
                msaa: Some(Msaa::new(n).expect("a count the adapter has")),
                ..Config::mode(BenchMode::Phong).variant(format!("{n}× MSAA"))
            })
            .collect();
        let mut cells = self.time(&mut scene, &configs)?;
        let one = cells[0].frame().median_ms;
        for (cell, config) in cells.iter_mut().zip(&configs) {
            let saved = self.renderer.settings;
            self.renderer.settings.msaa_override = config.msaa;
            let shown = self.renderer.render(&mut scene.world, size);
            self.renderer.settings = saved;
            let shown = shown?;
            let c = compare_antialiased(&shown, &reference, &supersampled);
            cell.error = Some(ErrorFigures::of(&c));
            cell.msaa = Some(MsaaCell {
                samples: config.msaa.map_or(1, |m| m.samples()),
                edge_pixels: c.edge.pixels,
                edge_mean_levels: c.edge.mean_srgb_levels,
                edge_p99_levels: c.edge.p99_srgb_levels,
                edge_max_levels: c.edge.max_srgb_levels,
                edge_flip: c.flip_edge,
                interior_mean_levels: c.interior.mean_srgb_levels,
                off_ratio: cell.frame().median_ms / one,
            });
        }
        self.bar.inc(1);
        Ok(cells)
    }

    /// The planar mirror's rows: `mirror-plane` in each shading path with its reflection
    /// pass, and with the mirror off (kr = 0: no pass), timed in one run; each row's error is
    /// its mirror pixels' against the exact rays (the reference of the scene with the mirror).
    pub(crate) fn mirrors(&mut self) -> Result<Vec<Cell>> {
        let size = self.matrix.size;
        let scene = |variant: &str| Scene {
            group: "mirrors",
            label: format!("mirror-plane, {variant}"),
            n: None,
            k: None,
            segments: None,
            shininess: None,
            world: engine::scenes::build("mirror-plane").expect("a built-in scene"),
        };
        let mut with = scene("planar reflection");
        self.bar.set_message(with.label.clone());
        let mut without = scene("mirror off (kr = 0)");
        for mut m in without
            .world
            .query::<&mut engine::scene::Material>()
            .iter_mut(&mut without.world)
        {
            m.kr = 0.0;
        }
        BenchMode::Phong.apply(self.renderer, &mut with.world)?;
        let reference = engine::reference::render_reference(&mut with.world, size)
            .context("mirror-plane: the reference")?;
        let masks = mirror_masks(&reference);
        let paths = [BenchMode::Phong, BenchMode::Gouraud, BenchMode::Flat];
        let mut cells = Vec::new();
        for (scene, variant) in [
            (&mut with, "planar reflection"),
            (&mut without, "mirror off"),
        ] {
            let configs: Vec<Config> = paths
                .iter()
                .map(|&m| Config::mode(m).variant(variant))
                .collect();
            let timed = self.time(scene, &configs)?;
            cells.extend(self.with_mirror_error(scene, timed, &reference, &masks)?);
        }
        self.bar.inc(1);
        cells.extend(self.probes()?);
        Ok(cells)
    }

    /// The environment probe's rows: `chrome-room`'s chrome sphere read from its probe,
    /// parallax-corrected against the room's box, in each path at the default 256² a face;
    /// Phong at 64² and 128², without the room's box, and with the probe drawn on every frame
    /// (the others keep it: nothing in the scene moves); and the sphere's mirror off (kr = 0:
    /// no probe) in each path. Each variant is a world of its own, timed apart (switching
    /// the optics between frames would have every frame draw the probe again); each row's
    /// error is its mirror pixels' against the exact rays.
    fn probes(&mut self) -> Result<Vec<Cell>> {
        let size = self.matrix.size;
        let paths = [BenchMode::Phong, BenchMode::Gouraud, BenchMode::Flat];
        let variants: [(&str, &[BenchMode]); 6] = [
            ("probe 256, room", &paths),
            ("probe 64, room", &paths[..1]),
            ("probe 128, room", &paths[..1]),
            ("probe 256, no room", &paths[..1]),
            ("probe 256, drawn every frame", &paths[..1]),
            ("mirror off", &paths),
        ];
        let mut reference_world = engine::scenes::build("chrome-room").expect("a built-in scene");
        BenchMode::Phong.apply(self.renderer, &mut reference_world)?;
        let reference = engine::reference::render_reference(&mut reference_world, size)
            .context("chrome-room: the reference")?;
        let masks = mirror_masks(&reference);
        let mut cells = Vec::new();
        for (variant, modes) in variants {
            let mut scene = Scene {
                group: "probes",
                label: format!("chrome-room, {variant}"),
                n: None,
                k: None,
                segments: None,
                shininess: None,
                world: engine::scenes::build("chrome-room").expect("a built-in scene"),
            };
            self.bar.set_message(scene.label.clone());
            let world = &mut scene.world;
            let mut optics = *world.resource::<engine::scene::OpticsSettings>();
            match variant {
                "probe 64, room" => optics.probe_size = 64,
                "probe 128, room" => optics.probe_size = 128,
                "probe 256, no room" => optics.room = None,
                "mirror off" => {
                    for mut m in world
                        .query::<&mut engine::scene::Material>()
                        .iter_mut(world)
                    {
                        m.kr = 0.0;
                    }
                }
                _ => {}
            }
            world.insert_resource(optics);
            let configs: Vec<Config> = (modes.iter())
                .map(|&m| Config {
                    probes_every_frame: variant.ends_with("every frame"),
                    ..Config::mode(m).variant(variant)
                })
                .collect();
            let timed = self.time(&mut scene, &configs)?;
            cells.extend(self.with_mirror_error(&mut scene, timed, &reference, &masks)?);
        }
        self.bar.inc(1);
        Ok(cells)
    }

    /// `cells` with their error: each cell's frame in its path, its mirror pixels (`masks`)
    /// against the exact rays.
    fn with_mirror_error(
        &mut self,
        scene: &mut Scene,
        mut cells: Vec<Cell>,
        reference: &engine::reference::ReferenceImage,
        masks: &Masks,
    ) -> Result<Vec<Cell>> {
        let size = self.matrix.size;
        for cell in &mut cells {
            let saved = self.renderer.settings;
            cell.mode.apply(self.renderer, &mut scene.world)?;
            let linear = self.renderer.render_linear(&mut scene.world, size);
            self.renderer.settings = saved;
            let c = compare_linear(&linear?, reference, masks);
            cell.error = Some(ErrorFigures::of(&c));
        }
        Ok(cells)
    }

    /// Every MSAA row: the spheres at N = 20 and N = 40 (sub-pixel triangles), K = 8, and
    /// the tessellation sweep at n = 64.
    pub(crate) fn msaa_rows(&mut self, quick: bool) -> Result<Vec<Cell>> {
        let mut cells = self.msaa(spheres(20, 8))?;
        if quick {
            return Ok(cells);
        }
        cells.extend(self.msaa(spheres(40, 8))?);
        for segments in [8, 32, 128, 512] {
            cells.extend(self.msaa(tessellation(segments, 64.0))?);
        }
        Ok(cells)
    }
}

/// The reference's interior mirror pixels, its edges as they are: the mirror and probe rows'
/// masks.
fn mirror_masks(reference: &engine::reference::ReferenceImage) -> Masks {
    let masks = Masks::from_reference(reference);
    Masks {
        interior: (reference.optics.iter().zip(&masks.interior))
            .map(|(o, &interior)| interior && o.kind == engine::reference::OpticalKind::Mirror)
            .collect(),
        edge: masks.edge,
    }
}

//! The WGSL lighting function against the Rust f64 one, on the GPU, over 100 000 random
//! inputs and a set of adversarial ones.
//!
//! The check is a forward-error bound where the model is well conditioned, and a
//! backward-error check where it is not: the model has discontinuities (the specular term
//! switches off at N·L = 0, a spot light at its cone edge, any light at its range), and there a
//! one-ulp difference in f32 flips the answer. Near one, the GPU's answer is accepted if it
//! equals (within the bound) the f64 answer for an input within 2⁻¹⁸ relative of the given
//! one. Every result, on every input, must be finite.

mod support;

use bytemuck::{Pod, Zeroable};
use engine::lighting;
use engine::lighting::LightKind;
use engine::random::SplitMix64;
use engine::render::gpu_types::LightRaw;
use glam::{DVec3, Vec3};
use wgpu::util::DeviceExt;

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct ProbeCase {
    light: LightRaw,
    position: [f32; 3],
    shininess: f32,
    normal: [f32; 3],
    /// 1: Blinn–Phong.
    blinn: u32,
    to_viewer: [f32; 4],
    ka: [f32; 4],
    kd: [f32; 4],
    ks: [f32; 4],
}

fn v4(v: DVec3) -> [f32; 4] {
    let v = v.as_vec3();
    [v.x, v.y, v.z, 0.0]
}

/// The f64 model on exactly the f32 values the GPU receives.
fn reference(c: &ProbeCase) -> DVec3 {
    let d = |a: [f32; 3]| Vec3::from_array(a).as_dvec3();
    let d4 = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]).as_dvec3();
    let light = lighting::f64::Light {
        kind: LightKind::from_code(c.light.kind).expect("a light kind"),
        position: d(c.light.position),
        direction: d(c.light.direction),
        intensity: d(c.light.intensity),
        attenuation: d(c.light.attenuation),
        range: c.light.range as f64,
        cos_cutoff: c.light.cos_cutoff as f64,
        exponent: c.light.exponent as f64,
        right: d(c.light.right),
        flaps_min: d(c.light.flaps_min),
        flaps_max: d(c.light.flaps_max),
    };
    let surface = lighting::f64::Surface {
        position: d(c.position),
        normal: d(c.normal),
        blinn: c.blinn != 0,
        to_viewer: d4(c.to_viewer),
        ka: d4(c.ka),
        kd: d4(c.kd),
        ks: d4(c.ks),
        shininess: c.shininess as f64,
    };
    lighting::f64::light_contribution(&light, &surface)
}

fn random_case(rng: &mut SplitMix64) -> ProbeCase {
    let kind = LightKind::ALL[(rng.next_u64() % LightKind::ALL.len() as u64) as usize];
    let position = DVec3::new(
        rng.range(-10.0, 10.0),
        rng.range(-10.0, 10.0),
        rng.range(-10.0, 10.0),
    );
    let surface = DVec3::new(
        rng.range(-10.0, 10.0),
        rng.range(-10.0, 10.0),
        rng.range(-10.0, 10.0),
    );
    let normal = rng.unit_vector() * rng.range(0.5, 2.0); // interpolated normals are not unit
    // Put the light on the lit side two times out of three, so specular terms are exercised.
    let to_viewer = rng.unit_vector();
    let pick = |rng: &mut SplitMix64, choices: &[f64]| {
        choices[(rng.next_u64() % choices.len() as u64) as usize]
    };
    let shininess =
        pick(rng, &[0.0, 1.0, 8.0, 64.0, 512.0, 4096.0, 10_000.0]) * rng.range(0.5, 1.0);
    let direction = rng.unit_vector();
    let right = direction.any_orthonormal_vector();
    // Warn flaps: each bound present half the time, within the region the points occupy.
    let bound = |rng: &mut SplitMix64, none: f64| {
        if rng.next_f64() < 0.5 {
            none
        } else {
            rng.range(-8.0, 8.0)
        }
    };
    let flaps_min = DVec3::new(
        bound(rng, -f64::MAX),
        bound(rng, -f64::MAX),
        bound(rng, -f64::MAX),
    );
    let flaps_max = flaps_min.max(DVec3::new(
        bound(rng, f64::MAX),
        bound(rng, f64::MAX),
        bound(rng, f64::MAX),
    ));
    let light = lighting::f64::Light {
        kind,
        position,
        direction,
        intensity: DVec3::new(
            rng.range(0.0, 4.0),
            rng.range(0.0, 4.0),
            rng.range(0.0, 4.0),
        ),
        attenuation: DVec3::new(
            pick(rng, &[0.0, 1.0]) * rng.next_f64(),
            rng.next_f64(),
            rng.next_f64(),
        ),
        range: if rng.next_f64() < 0.5 {
            f64::MAX
        } else {
            rng.range(1.0, 30.0)
        },
        cos_cutoff: if kind == LightKind::Warn && rng.next_f64() < 0.5 {
            -1.0
        } else {
            rng.range(0.0, 1.0)
        },
        exponent: rng.range(0.0, 100.0),
        right,
        flaps_min,
        flaps_max,
    };

    ProbeCase {
        light: LightRaw::from_light(&light, DVec3::ZERO),
        position: surface.as_vec3().to_array(),
        shininess: shininess as f32,
        normal: normal.as_vec3().to_array(),
        blinn: (rng.next_f64() < 0.3) as u32,
        to_viewer: v4(to_viewer),
        ka: v4(DVec3::splat(rng.next_f64())),
        kd: v4(DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64())),
        ks: v4(DVec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64())),
    }
}

/// Inputs at and around every guard and discontinuity of the model.
fn adversarial_cases() -> Vec<ProbeCase> {
    let base = |light_position: DVec3, normal: DVec3, shininess: f32| {
        let light = lighting::f64::Light {
            kind: LightKind::Point,
            position: light_position,
            direction: DVec3::NEG_Y,
            intensity: DVec3::ONE,
            attenuation: DVec3::new(1.0, 0.0, 0.0),
            cos_cutoff: 0.0,
            exponent: 1.0,
            ..Default::default()
        };
        ProbeCase {
            light: LightRaw::from_light(&light, DVec3::ZERO),
            position: [0.0; 3],
            shininess,
            normal: normal.as_vec3().to_array(),
            blinn: 0,
            to_viewer: v4(DVec3::new(0.0, 1.0, 0.0)),
            ka: [0.5; 4],
            kd: [0.5; 4],
            ks: [0.5; 4],
        }
    };
    let mut cases = Vec::new();
    // Grazing light: N·L exactly 0 and just either side of it.
    for y in [0.0, 1e-7, -1e-7, 1e-30, -1e-30, f32::MIN_POSITIVE as f64] {
        cases.push(base(DVec3::new(1.0, y, 0.0), DVec3::Y, 16.0));
    }
    // The light exactly at the point (d = 0), with and without a0, and just off it.
    for (p, a) in [
        (0.0, [1.0, 0.0, 0.0]),
        (0.0, [0.0, 1.0, 1.0]),
        (1e-20, [0.0, 0.0, 1.0]),
        (1e-3, [0.0, 0.0, 1e-8]),
    ] {
        let mut c = base(DVec3::new(0.0, p, 0.0), DVec3::Y, 16.0);
        c.light.attenuation = a;
        cases.push(c);
    }
    // Attenuation all zero (rejected at scene build; the function must still stay finite).
    let mut c = base(DVec3::new(0.0, 1.0, 0.0), DVec3::Y, 16.0);
    c.light.attenuation = [0.0; 3];
    cases.push(c);
    // Zero, tiny and denormal normals.
    for n in [
        DVec3::ZERO,
        DVec3::splat(1e-20),
        DVec3::new(0.0, 1e-40, 0.0),
        DVec3::new(0.0, 1e-12, 0.0),
    ] {
        cases.push(base(DVec3::new(0.3, 1.0, 0.2), n, 16.0));
    }
    // Shininess 0, 1, 10^4, with R·V exactly 1, just below, and exactly 0.
    for n in [0.0, 1.0, 10_000.0] {
        cases.push(base(DVec3::new(0.0, 1.0, 0.0), DVec3::Y, n)); // R = V
        cases.push(base(DVec3::new(1e-4, 1.0, 0.0), DVec3::Y, n));
        let mut c = base(DVec3::new(1.0, 1.0, 0.0), DVec3::Y, n);
        c.to_viewer = v4(DVec3::new(1.0, 1.0, 0.0).normalize()); // R·V = 0
        cases.push(c);
    }
    // ks = 0 and kd = 0.
    let mut c = base(DVec3::new(0.2, 1.0, 0.0), DVec3::Y, 32.0);
    c.ks = [0.0; 4];
    cases.push(c);
    c.ks = [0.5; 4];
    c.kd = [0.0; 4];
    cases.push(c);
    // A spot light whose cone edge passes exactly through the point, exponent 0 and large.
    for exponent in [0.0f32, 1.0, 500.0] {
        let mut c = base(DVec3::new(0.0, 1.0, 0.0), DVec3::Y, 16.0);
        c.light.kind = LightKind::Spot.code();
        c.light.direction = DVec3::new(1.0, -1.0, 0.0).normalize().as_vec3().to_array();
        c.light.cos_cutoff = std::f32::consts::FRAC_1_SQRT_2; // 45°: the point sits on the edge
        c.light.exponent = exponent;
        cases.push(c);
        c.light.cos_cutoff = 0.0; // a 90° cone: behind the apex is dark
        c.light.direction = [0.0, 1.0, 0.0];
        cases.push(c);
    }
    // At the range, and far away.
    let mut c = base(DVec3::new(0.0, 2.0, 0.0), DVec3::Y, 16.0);
    c.light.range = 2.0;
    cases.push(c);
    cases.push(base(DVec3::new(0.0, 1e18, 0.0), DVec3::Y, 16.0));
    // A Warn light whose flap passes exactly through the point, and its cone edge through it;
    // Blinn–Phong with H exactly N and with L + V = 0.
    for flap in [0.0f32, 1e-7, -1e-7] {
        let mut c = base(DVec3::new(0.0, 1.0, 0.0), DVec3::Y, 16.0);
        c.light.kind = LightKind::Warn.code();
        c.light.right = [1.0, 0.0, 0.0];
        c.light.flaps_min = [flap, -f32::MAX, -f32::MAX];
        c.light.flaps_max = [f32::MAX; 3];
        cases.push(c);
    }
    let mut c = base(DVec3::new(1.0, 1.0, 0.0), DVec3::Y, 16.0);
    c.light.kind = LightKind::Warn.code();
    c.light.right = [0.0, 0.0, 1.0];
    c.light.cos_cutoff = std::f32::consts::FRAC_1_SQRT_2;
    c.light.direction = [0.0, -1.0, 0.0];
    cases.push(c);
    let mut c = base(DVec3::new(0.0, 1.0, 0.0), DVec3::Y, 64.0);
    c.blinn = 1;
    cases.push(c);
    c.to_viewer = v4(DVec3::NEG_Y);
    c.light.position = DVec3::new(0.0, 1.0, 0.0).as_vec3().to_array();
    cases.push(c); // L + V = 0: H undefined, must not be NaN
    // A directional light with a zero direction (never gathered, but must stay finite).
    let mut c = base(DVec3::ZERO, DVec3::Y, 16.0);
    c.light.kind = LightKind::Directional.code();
    c.light.direction = [0.0; 3];
    cases.push(c);
    cases
}

fn run_on_gpu(cases: &[ProbeCase]) -> Vec<[f32; 4]> {
    run_probe(include_str!("lighting_probe.wgsl"), "probe", cases, 1)
}

/// Runs `entry` of the lighting library with `probe` appended over `cases`, reading back
/// `outputs` vec4s per case.
fn run_probe<T: Pod>(probe: &str, entry: &str, cases: &[T], outputs: usize) -> Vec<[f32; 4]> {
    let renderer = support::renderer();
    let (device, queue) = (&renderer.gpu.device, &renderer.gpu.queue);
    let source = engine::render::shaders::lighting_library() + probe;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("lighting probe"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("lighting probe"),
        layout: None,
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    });
    let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("cases"),
        contents: bytemuck::cast_slice(cases),
        usage: wgpu::BufferUsages::STORAGE,
    });
    let size = (cases.len() * 16 * outputs) as u64;
    let output = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("results"),
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("results readback"),
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("probe"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 8,
                resource: input.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 9,
                resource: output.as_entire_binding(),
            },
        ],
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups((cases.len() as u32).div_ceil(64), 1, 1);
    }
    encoder.copy_buffer_to_buffer(&output, 0, &readback, 0, size);
    queue.submit([encoder.finish()]);
    readback
        .slice(..)
        .map_async(wgpu::MapMode::Read, |r| r.expect("map results"));
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("poll");
    let data = readback.slice(..).get_mapped_range().expect("mapped");
    bytemuck::cast_slice(&data).to_vec()
}

/// Forward bound: f32 rounds each operation to 2⁻²⁴ relative; `pow(x, n)` multiplies the
/// relative error of x by n. So: |GPU − f64| ≤ 1e-5 + (2e-6 + 2e-7·n)·|f64| per channel.
fn within_bound(gpu: DVec3, reference: DVec3, shininess: f64) -> bool {
    let relative = 2e-6 + 2e-7 * shininess;
    (gpu - reference)
        .abs()
        .cmple(DVec3::splat(1e-5) + reference.abs() * relative)
        .all()
}

/// Perturbs the geometric inputs by up to 2⁻¹⁸ relative.
fn perturbed(c: &ProbeCase, rng: &mut SplitMix64) -> ProbeCase {
    let mut p = *c;
    let mut nudge = |v: &mut [f32]| {
        for x in v.iter_mut().take(3) {
            *x *= 1.0 + (rng.range(-1.0, 1.0) * 2f64.powi(-18)) as f32;
            *x += (rng.range(-1.0, 1.0) * 1e-7) as f32;
        }
    };
    nudge(&mut p.light.position);
    nudge(&mut p.light.direction);
    nudge(&mut p.position);
    nudge(&mut p.normal);
    nudge(&mut p.light.flaps_min);
    nudge(&mut p.light.flaps_max);
    nudge(&mut p.to_viewer);
    p.light.cos_cutoff *= 1.0 + (rng.range(-1.0, 1.0) * 2f64.powi(-18)) as f32;
    p.light.range *= 1.0 + (rng.range(-1.0, 1.0) * 2f64.powi(-18)) as f32;
    p
}

#[test]
fn wgsl_lighting_matches_the_rust_f64_model_on_random_and_adversarial_inputs() {
    let mut rng = SplitMix64(2024);
    let adversarial = adversarial_cases();
    let mut cases: Vec<ProbeCase> = adversarial.clone();
    cases.extend((0..100_000).map(|_| random_case(&mut rng)));
    let results = run_on_gpu(&cases);
    // Every kind of light is drawn often among the random cases.
    for kind in LightKind::ALL {
        let drawn = (cases.iter().skip(adversarial.len()))
            .filter(|c| c.light.kind == kind.code())
            .count();
        assert!(drawn > 20_000, "only {drawn} random cases of {kind:?}");
    }

    let (mut worst_abs, mut worst_rel, mut ill_conditioned) = (0.0f64, 0.0f64, 0usize);
    for (i, (case, out)) in cases.iter().zip(&results).enumerate() {
        let gpu = Vec3::new(out[0], out[1], out[2]).as_dvec3();
        assert!(
            gpu.is_finite(),
            "case {i} gave a non-finite colour {gpu} for {case:?}"
        );
        let expected = reference(case);
        if within_bound(gpu, expected, case.shininess as f64) {
            let diff = (gpu - expected).abs().max_element();
            worst_abs = worst_abs.max(diff);
            worst_rel = worst_rel.max(diff / expected.abs().max_element().max(1e-3));
            continue;
        }
        let accepted = (0..64).any(|_| {
            let nearby = perturbed(case, &mut rng);
            within_bound(gpu, reference(&nearby), case.shininess as f64)
        });
        assert!(
            accepted,
            "case {i}: GPU {gpu} vs f64 {expected} (diff {}), and no input within 2^-18 explains it: {case:?}",
            (gpu - expected).abs().max_element()
        );
        ill_conditioned += 1;
    }
    eprintln!(
        "{} cases ({} adversarial): largest well-conditioned difference {worst_abs:.3e} absolute, \
         {worst_rel:.3e} relative; {ill_conditioned} cases at a discontinuity accepted by backward error",
        cases.len(),
        adversarial.len()
    );
    // Measured on lavapipe and GL-llvmpipe (Mesa 22.3.6): 1.6e-4 absolute, 4.3e-4 relative,
    // the largest at shininess near 10^4 where pow magnifies f32 rounding. Twice that allowed.
    assert!(
        worst_rel < 1e-3,
        "largest relative difference {worst_rel:.3e} exceeds 1e-3"
    );
    // The random set must mostly be well conditioned, or the check has lost its teeth.
    assert!(
        ill_conditioned < 100,
        "{ill_conditioned} ill-conditioned cases"
    );
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct BounceCase {
    normal: [f32; 3],
    kr: f32,
    to_viewer: [f32; 3],
    kt: f32,
    ior: f32,
    fresnel: u32,
    pad: [f32; 2],
}

/// The WGSL `bounce` (mirror and refracted directions, their weights) against the f64 one on
/// the same f32 inputs. Bound: the directions are a few operations deep (a dot, a sqrt, a
/// normalisation), so within 1e-5 of the f64 ones, except T near the critical angle, where
/// dT/dk grows as 1/√k: there T is checked only where cos θt > 0.01 (error below 1e-3), and a
/// case whose f32 and f64 answers disagree on total internal reflection must lie within
/// 1e-4 of it (|k| < 1e-4, one rounding either side); the weights likewise (see below).
#[test]
fn wgsl_bounce_matches_the_rust_f64_one() {
    let mut rng = SplitMix64(77);
    let mut cases = Vec::new();
    for i in 0..20_000 {
        let normal = rng.unit_vector() * rng.range(0.5, 2.0);
        let mut to_viewer = rng.unit_vector();
        // A share of grazing views, where the model's branches switch.
        if i % 5 == 0 {
            let n = normal.normalize();
            to_viewer = (to_viewer - n * to_viewer.dot(n) * rng.range(0.98, 1.0)).normalize();
        }
        let f = |v: DVec3| v.as_vec3().to_array();
        cases.push(BounceCase {
            normal: f(normal),
            kr: rng.range(0.0, 1.0) as f32,
            to_viewer: f(to_viewer),
            kt: rng.range(0.0, 1.0) as f32,
            ior: rng.range(0.3, 3.0) as f32,
            fresnel: (rng.next_u64() % 2) as u32,
            pad: [0.0; 2],
        });
    }
    let out = run_probe(include_str!("bounce_probe.wgsl"), "bounce_probe", &cases, 2);
    let (mut total_reflections, mut near_critical) = (0, 0);
    for (i, c) in cases.iter().enumerate() {
        let d = |a: [f32; 3]| Vec3::from_array(a).as_dvec3();
        let (n, v) = (d(c.normal), d(c.to_viewer));
        let exact =
            lighting::f64::bounce(n, v, c.kr as f64, c.kt as f64, c.ior as f64, c.fresnel != 0);
        let [r, t] = [out[2 * i], out[2 * i + 1]];
        let gpu_r = Vec3::new(r[0], r[1], r[2]).as_dvec3();
        let gpu_t = Vec3::new(t[0], t[1], t[2]).as_dvec3();
        assert!(gpu_r.is_finite() && gpu_t.is_finite() && r[3].is_finite() && t[3].is_finite());
        let cos_i = n.normalize().dot(v).abs();
        let eta = if n.dot(v) >= 0.0 {
            1.0 / c.ior as f64
        } else {
            c.ior as f64
        };
        let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
        if (gpu_t == DVec3::ZERO) != (exact.refracted == DVec3::ZERO) {
            assert!(k.abs() < 1e-4, "case {i}: TIR disagrees at k = {k}: {c:?}");
            near_critical += 1;
            continue;
        }
        total_reflections += usize::from(exact.refracted == DVec3::ZERO);
        assert!(
            (gpu_r - exact.reflected).length() < 1e-5,
            "case {i}: R {gpu_r} vs {}",
            exact.reflected
        );
        // Schlick's F leaving the glass uses cos θt = √k, whose slope is 2.5/√k: f32 rounds
        // k = 1 − η²(1 − cos²) to about 1e-6·η² (a few roundings of terms of size η²), which
        // moves kt·F by kt·2.5e-6·η²/√k (GL-llvmpipe's largest, in docs/ACCURACY.md, sits
        // well inside it).
        let weight_bound = 1e-5
            + if k > 0.0 {
                c.kt as f64 * 2.5e-6 * eta.max(1.0).powi(2) / k.sqrt()
            } else {
                0.0
            };
        assert!(
            (r[3] as f64 - exact.reflect_weight).abs() < weight_bound,
            "case {i}: w_r {} vs {} at k = {k:e}: {c:?}",
            r[3],
            exact.reflect_weight
        );
        assert!(
            (t[3] as f64 - exact.refract_weight).abs() < weight_bound,
            "case {i}: w_t {} vs {} at k = {k:e}: {c:?}",
            t[3],
            exact.refract_weight
        );
        if exact.refracted.dot(n.normalize()).abs() > 0.01 {
            assert!(
                (gpu_t - exact.refracted).length() < 1e-3,
                "case {i}: T {gpu_t} vs {}",
                exact.refracted
            );
        }
    }
    // Both branches are exercised.
    assert!(
        total_reflections > 1_000,
        "{total_reflections} total internal reflections"
    );
    assert!(
        near_critical < 20,
        "{near_critical} cases at the critical angle"
    );
}

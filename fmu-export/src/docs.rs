//! documentation/index.html of each FMU: what the model is, its conventions, every variable, and
//! a plot (inline SVG) of its default experiment computed by the model itself.

use fmu_core::sim::{ModelInfo, Role, Simulation, VarType};
use model_description::{Causality, ModelDescription};

use crate::platform::FmiVersion;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Runs the default experiment with the start values and returns the time series of the states
/// (up to `max_series` of them) for the plot.
fn default_run(
    info: &ModelInfo,
    create: fn() -> Box<dyn Simulation>,
    max_series: usize,
) -> Result<(Vec<f64>, Vec<(String, Vec<f64>)>), String> {
    let mut sim = create();
    let mut values = info.start_values();
    if let Some(ex) = &info.example {
        for (name, v) in &ex.start_values {
            let var = info
                .by_name(name)
                .ok_or_else(|| format!("the example sets {name}, which the model does not have"))?;
            values[var.vr as usize] = *v;
        }
    }
    let derivs = vec![0.0; values.len()];
    sim.initialize(
        &mut values,
        info.experiment.start,
        Some(info.experiment.tolerance),
    )
    .map_err(|e| e.to_string())?;
    let plotted: Vec<usize> = info
        .variables
        .iter()
        .filter(|v| {
            matches!(
                v.role,
                Role::State {
                    derivative_of: None,
                    ..
                }
            ) && v.unit == "rad"
        })
        .map(|v| v.vr as usize)
        .take(max_series)
        .collect();
    let mut t = vec![info.experiment.start];
    let mut series: Vec<(String, Vec<f64>)> = plotted
        .iter()
        .map(|&k| (info.variables[k].name.clone(), vec![values[k]]))
        .collect();
    let n =
        ((info.experiment.stop - info.experiment.start) / info.experiment.step).round() as usize;
    for i in 1..=n {
        let te = if i == n {
            info.experiment.stop
        } else {
            info.experiment.start + i as f64 * info.experiment.step
        };
        sim.do_step(&mut values, te, &derivs)
            .map_err(|e| e.to_string())?;
        sim.step_outputs(&mut values).map_err(|e| e.to_string())?;
        t.push(te);
        for (s, &k) in series.iter_mut().zip(&plotted) {
            s.1.push(values[k]);
        }
    }
    Ok((t, series))
}

fn svg_plot(t: &[f64], series: &[(String, Vec<f64>)], ylabel: &str, scale: f64) -> String {
    let (w, h, ml, mr, mt, mb) = (720.0, 360.0, 60.0, 150.0, 20.0, 40.0);
    let (t0, t1) = (t[0], *t.last().unwrap_or(&1.0));
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (_, y) in series {
        for v in y {
            lo = lo.min(v * scale);
            hi = hi.max(v * scale);
        }
    }
    if !(hi > lo) {
        hi = lo + 1.0;
    }
    let px = |x: f64| ml + (x - t0) / (t1 - t0).max(1e-12) * (w - ml - mr);
    let py = |y: f64| mt + (hi - y) / (hi - lo) * (h - mt - mb);
    let colours = [
        "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
    ];
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">"#
    );
    s += &format!(
        r#"<rect x="{ml}" y="{mt}" width="{}" height="{}" fill="none" stroke="gray"/>"#,
        w - ml - mr,
        h - mt - mb
    );
    for k in 0..=4 {
        let y = lo + (hi - lo) * k as f64 / 4.0;
        s += &format!(
            r#"<text x="{}" y="{}" text-anchor="end">{:.1}</text>"#,
            ml - 4.0,
            py(y) + 4.0,
            y + 0.0
        );
        let x = t0 + (t1 - t0) * k as f64 / 4.0;
        s += &format!(
            r#"<text x="{}" y="{}" text-anchor="middle">{:.2}</text>"#,
            px(x),
            h - mb + 16.0,
            x
        );
    }
    s += &format!(
        r#"<text x="{}" y="{}" text-anchor="middle">t (s)</text>"#,
        (ml + w - mr) / 2.0,
        h - 6.0
    );
    s += &format!(
        r#"<text x="14" y="{}" transform="rotate(-90 14 {})" text-anchor="middle">{}</text>"#,
        h / 2.0,
        h / 2.0,
        esc(ylabel)
    );
    for (i, (name, y)) in series.iter().enumerate() {
        let c = colours[i % colours.len()];
        let pts: Vec<String> = t
            .iter()
            .zip(y)
            .map(|(a, b)| format!("{:.1},{:.1}", px(*a), py(b * scale)))
            .collect();
        s += &format!(
            r#"<polyline fill="none" stroke="{c}" stroke-width="1.5" points="{}"/>"#,
            pts.join(" ")
        );
        s += &format!(
            r#"<text x="{}" y="{}" fill="{c}">{}</text>"#,
            w - mr + 8.0,
            mt + 16.0 + 16.0 * i as f64,
            esc(name)
        );
    }
    s + "</svg>"
}

/// The documentation page of an FMU of `version`; `md` is the model's FMI 2.0 description (the
/// variables it lists are the model's table; FMI 3.0 adds `time` and the event indicators, which
/// the page does not list).
pub fn index_html(
    info: &ModelInfo,
    md: &ModelDescription,
    create: fn() -> Box<dyn Simulation>,
    version: FmiVersion,
) -> String {
    let mut h = String::new();
    h += &format!("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{0}</title>\n<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;font-size:90%}}th{{background:#eee}}</style></head><body>\n<h1>{0}</h1>\n<p>{1}</p>\n<p>{2}</p>\n", esc(info.name), esc(info.description), esc(info.documentation));
    h += &format!("<p>FMI {} Co-Simulation and Model Exchange, {} <code>{}</code>. Default experiment: {} s to {} s, communication step {} s, tolerance {}.</p>\n", version.number(), if version == FmiVersion::Fmi2 { "GUID" } else { "instantiationToken" }, esc(&md.guid), info.experiment.start, info.experiment.stop, info.experiment.step, info.experiment.tolerance);
    let f = if version == FmiVersion::Fmi2 {
        "fmi2"
    } else {
        "fmi3"
    };
    let tolerance_from = if version == FmiVersion::Fmi2 {
        "fmi2SetupExperiment"
    } else {
        "fmi3EnterInitializationMode"
    };
    h += &format!("<h2>Conventions</h2>\n<ul><li>Planar sagittal frame: x forward, y up, gravity along -y; SI units; angles in rad (display unit deg).</li>\n<li>Parameters are fixed: set them before {f}ExitInitializationMode. States (initial=\"exact\") take their start values as the initial condition.</li>\n<li>A tolerance given to {tolerance_from} replaces the parameter solver_rtol. Every {f}DoStep lands exactly on t + h.</li>\n<li>Model Exchange: the continuous states are the variables the derivatives of ModelStructure name, in that order; the importer's solver integrates them.</li>\n<li>Every refused call returns {f}Error (or {f}Discard for a step the integrator cannot complete) and logs the reason through the importer's logger.</li></ul>\n");
    match default_run(info, create, 6) {
        Ok((t, series)) => {
            let caption = match &info.example {
                Some(ex) => ex.caption.to_string(),
                None => "The default experiment with the start values.".to_string(),
            };
            h += &format!("<h2>Example</h2>\n<p>{} Integrated by the FMU's own integrator over the default experiment; angles in degrees.</p>\n", esc(&caption));
            h += &svg_plot(&t, &series, "angle (deg)", 180.0 / std::f64::consts::PI);
            h += "\n";
        }
        Err(e) => {
            h += &format!(
                "<p>The default experiment could not be run: {}</p>\n",
                esc(&e)
            )
        }
    }
    h += "<h2>Variables</h2>\n<table><tr><th>#</th><th>name</th><th>vr</th><th>causality</th><th>variability</th><th>initial</th><th>type</th><th>start</th><th>unit</th><th>description</th></tr>\n";
    for (i, (v, sv)) in info.variables.iter().zip(&md.model_variables).enumerate() {
        let start = match (&v.role, v.ty) {
            (Role::Output { .. }, _) => String::new(),
            (_, VarType::Boolean) => (v.start != 0.0).to_string(),
            _ => format!("{}", v.start),
        };
        let caus = format!("{:?}", sv.causality).to_lowercase();
        let var = format!("{:?}", sv.variability).to_lowercase();
        let init = sv
            .initial
            .map(|x| format!("{x:?}").to_lowercase())
            .unwrap_or_default();
        h += &format!(
            "<tr><td>{}</td><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:?}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            i + 1,
            esc(&v.name),
            v.vr,
            caus,
            var,
            init,
            v.ty,
            esc(&start),
            esc(v.unit),
            esc(&v.description)
        );
    }
    h += "</table>\n";
    let n_in = md
        .model_variables
        .iter()
        .filter(|v| v.causality == Causality::Input)
        .count();
    h += &format!(
        "<p>{} variables, {} inputs, {} outputs.</p>\n</body></html>\n",
        md.model_variables.len(),
        n_in,
        md.model_structure.outputs.len()
    );
    h
}

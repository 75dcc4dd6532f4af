//! `documentation/index.html` of each FMU: what the model computes, its equations, and every
//! variable with causality, unit, start value and description, generated from the same model
//! statement as modelDescription.xml.

use fmi_export::{ModelDefinition, Value};

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The equations of each model, by modelIdentifier (a per-vehicle FMU's, `Quadrotor_<preset>`,
/// are its generic FMU's).
fn equations(identifier: &str) -> &'static str {
    match identifier.split('_').next().unwrap_or(identifier) {
        "Quadrotor" | "SixMotor" => {
            "<p>6-DOF Newton-Euler rigid body in the body frame (thesis 2-21) with the Coriolis terms kept, attitude as a unit quaternion:</p>\
<pre>p' = R(q) v          q' = 1/2 q (x) (0, w)\nm (v' + w x v) = sum_i F_i + F_body + R^T m g\nI w' + w x (I w) = sum_i (r_i x F_i - s_i d W_i^2 n_i - s_i J_TP W_i (w x n_i))</pre>\
<p>Rotor i (position r_i, unit axis n_i, spin s_i = +1 counter-clockwise about n_i): thrust F_i = b W_i^2 n_i, with the optional effects \
rotor drag -k W_i v_inplane, induced inflow -k W_i v_axial, advance ratio CT(J)/CT(0) = 1 + c1 J + c2 J^2, ground effect 1/(1 - k (R/4h)^2). \
Body aerodynamics (thesis 3-11..3-13): drag and lift 1/2 rho V^2 A c(alpha, V) from the table in resources/presets/aero/. \
Forces use the airspeed v - R^T wind. Frames: world z up; body x forward, y left, z up. The floor z = 0 holds the vehicle at rest until the rotors lift it; \
a landing is perfectly inelastic and z never becomes negative.</p>\
<p>Integration: classical RK4 with equal sub-steps no longer than <code>max_integration_step</code> that end exactly on the communication point \
(bit-for-bit repeatable, so rollback and serialised states repeat exactly).</p>\
<p>Presets: <code>preset</code> names a file in resources/presets/; each parameter the host does not set takes the preset's value. \
The sources of every preset number are in the preset file's <code>[sources]</code> table.</p>"
        }
        "Motor" => {
            "<p>DC motor with gearbox and propeller (thesis 2-47..2-66):</p>\
<pre>v = R i + L di/dt + K_E N W\n(J_P + eta N^2 J_M) W' = eta N K_M i - d W^2</pre>\
<p>With L = 0 the current is algebraic and the speed equation is exactly (2-64). The terminal voltage is the command clamped to [0, min(supply_voltage, max_voltage)]. \
Thrust b W^2, times CT(J)/CT(0) when the advance-ratio effect is on (J = axial_airspeed/(n D)). Electrical power v i.</p>"
        }
        "Battery" => {
            "<p>LiPo pack: <code>v = cells OCV(soc) - R_int i</code>, <code>soc' = -i/(3600 capacity)</code>, i the sum of the current inputs. \
The voltage uses the current held during the last step, so it has no direct feedthrough (no algebraic loop with the motors). \
The open-circuit voltage table comes from the preset.</p>"
        }
        "QuadController" | "SixMotorController" => {
            "<p><code>law = \"thesis\"</code>: the thesis's PD laws (chapter 4) with gains designed in closed form for the printed step times \
(Kp = wn^2, Kd = 2 zeta wn, zeta = 0.9): quadrotor roll, pitch, yaw and altitude U3 = m (g + Kp e_z + Kd e_z')/(cos phi cos theta); six-motor x (pushers), z, roll, yaw, \
plus a pitch hold the general model needs because the pushers sit below the centre of mass. \
<code>law = \"cascaded\"</code>: position -> velocity (PI) -> attitude -> rate (PI) -> torque, with a speed limit, a tilt limit, \
anti-windup by conditional integration, and the pushers giving the forward force of the six-motor design.</p>\
<p>Both allocate the wrench through the pseudo-inverse of the airframe's motion matrix E_B (computed from the preset's rotor data), \
yaw given up first when the rotors saturate; voltages are the steady-state inverse of the DC motor model (2-64) for the commanded speeds. \
The controller is sampled once per communication step; its outputs depend directly on its inputs.</p>"
        }
        "StepReference" => {
            "<p>Each reference holds <code>*_initial</code> and jumps to <code>*_final</code> at <code>step_time</code>. Outputs change only in fmi2DoStep.</p>"
        }
        "MissionPlanner" => {
            "<p>The thesis's mission (1-7): phase 0 climbs at A to <code>cruise_altitude</code>; 1 turns to face B; 2 flies to B; \
3 turns back to heading 0 once within <code>position_tolerance</code> of B and slower than 0.5 m/s; 4 descends; 5 has landed \
(<code>arrival_time</code> is set). Phases advance in fmi2DoStep from the measured inputs; the outputs have no direct feedthrough.</p>"
        }
        "Wind" => {
            "<p>Mean wind plus Dryden turbulence in the MIL-F-8785C low-altitude form: u along the mean wind's horizontal direction, v to its left, w up, \
with scale lengths L_w = h, L_u = L_v = h/(0.177 + 0.000823 h)^1.2 (h in ft) and intensities sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w/(0.177 + 0.000823 h)^0.4, \
at the frozen-field speed <code>airspeed</code>. The shaping filters are discretised exactly for each communication step, start in their stationary distribution, \
and draw step k's noise from a counter-based generator, so a restored FMU state repeats the turbulence. Connect <code>wind_x</code>, <code>wind_y</code>, <code>wind_z</code> \
to a plant's wind inputs.</p>"
        }
        _ => "<p>See the project README.</p>",
    }
}

/// Which value a model with a `preset` parameter uses, for that parameter's documentation.
fn precedence(definition: &ModelDefinition) -> String {
    let Some(Value::String(default)) = definition
        .variable("preset")
        .and_then(|p| p.var.start.as_ref())
    else {
        return String::new();
    };
    let default = escape(default);
    format!(
        "<h2>Parameters and the preset</h2>\n<p>A parameter the host sets is the value the model uses, whichever preset <code>preset</code> names; \
every parameter the host does not set takes the named preset's number. The start values in this modelDescription are the numbers of <code>{default}</code>. \
A host that writes every start value (PyFMI and several Modelica tools do) therefore flies <code>{default}</code>'s numbers even when it names another preset: \
the plant, motor and battery FMUs then log a warning naming the parameters set to <code>{default}</code>'s start values. For another vehicle, \
leave those parameters unset, or use the vehicle's own FMUs (<code>fmu-build --preset NAME</code> writes \
<code>Quadrotor_&lt;preset&gt;.fmu</code>, <code>Motor_&lt;preset&gt;.fmu</code> and for the six-motor vehicle <code>Battery_six_motor.fmu</code>, whose start values are that preset's numbers). \
After initialisation every parameter reads back the value in use.</p>\n"
    )
}

pub fn index_html(definition: &ModelDefinition) -> String {
    let info = &definition.info;
    let mut html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{id}</title>\
<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;text-align:left}}pre{{background:#f4f4f4;padding:1em}}</style></head><body>\n\
<h1>{id}</h1>\n<p>{description}</p>\n<p>FMI 2.0 co-simulation, GUID <code>{guid}</code>, version {version}.</p>\n<h2>Equations</h2>\n{equations}\n<h2>Variables</h2>\n\
<table><tr><th>name</th><th>causality</th><th>variability</th><th>type</th><th>unit</th><th>start</th><th>min</th><th>max</th><th>description</th></tr>\n",
        id = escape(&info.model_identifier),
        description = escape(&info.description),
        guid = escape(&definition.guid),
        version = escape(&info.version),
        equations = equations(&info.model_identifier),
    );
    for resolved in &definition.variables {
        let v = &resolved.var;
        let start = match &v.start {
            Some(Value::Real(x)) => format!("{x}"),
            Some(Value::Integer(x)) => format!("{x}"),
            Some(Value::Boolean(x)) => format!("{x}"),
            Some(Value::String(x)) => x.clone(),
            None => String::new(),
        };
        // The smallest positive normal number as min is how an inclusive bound says > 0.
        let number = |x: Option<f64>| match x {
            Some(x) if x == f64::MIN_POSITIVE => "&gt; 0".to_string(),
            Some(x) => x.to_string(),
            None => String::new(),
        };
        html.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(&v.name),
            v.causality.xml_name(),
            v.variability.xml_name(),
            v.var_type.xml_name(),
            escape(v.unit.as_deref().unwrap_or("")),
            escape(&start),
            number(v.min),
            number(v.max),
            escape(v.description.as_deref().unwrap_or(""))
        ));
    }
    html.push_str("</table>\n");
    html.push_str(&precedence(definition));
    html.push_str(&plant_sections(definition));
    html.push_str("</body></html>\n");
    html
}

/// The default preset a plant's `preset` parameter starts from.
fn default_preset(definition: &ModelDefinition) -> Option<multirotor::Preset> {
    let preset = definition.variable("preset")?;
    match &preset.var.start {
        Some(Value::String(name)) => multirotor::Preset::shipped(name).ok(),
        _ => None,
    }
}

/// Hover trim, rotor layout and an example wiring of a plant, for its default preset.
fn plant_sections(definition: &ModelDefinition) -> String {
    if definition.variable("hover_rotor_speed_1").is_none() {
        return String::new();
    }
    let Some(preset) = default_preset(definition) else {
        return String::new();
    };
    let Ok(vehicle) = preset.build() else {
        return String::new();
    };
    let mut html = format!(
        "<h2>Hover trim ({name})</h2>\n<p>For the default preset <code>{name}</code> (mass {mass} kg): \
command each <code>rotor_speed_N</code> with the calculated parameter <code>hover_rotor_speed_N</code>, which the FMU computes \
for the preset and parameters in use.</p>\n<table><tr><th>rotor</th><th>hover speed (rad/s)</th><th>(rpm)</th><th>motor voltage (V)</th><th>current (A)</th></tr>\n",
        name = escape(&preset.name),
        mass = vehicle.airframe.mass_kg,
    );
    match multirotor::trim::hover(&vehicle) {
        Ok(trim) => {
            for (i, w) in trim.rotor_speeds_rad_s.iter().enumerate() {
                html.push_str(&format!(
                    "<tr><td>{}</td><td>{w}</td><td>{:.1}</td><td>{:.4}</td><td>{:.4}</td></tr>\n",
                    i + 1,
                    w * 30.0 / std::f64::consts::PI,
                    trim.voltages_v[i],
                    trim.currents_a[i]
                ));
            }
            html.push_str(&format!(
                "</table>\n<p>Total electrical power {:.2} W.</p>\n",
                trim.total_power_w
            ));
        }
        Err(e) => html.push_str(&format!(
            "</table>\n<p>No hover trim: {}</p>\n",
            escape(&e.to_string())
        )),
    }
    html.push_str(&rotor_layout_svg(&vehicle.airframe));
    html.push_str(
        "<h2>Example wiring</h2>\n<pre>Open loop:  plant.rotor_speed_N = plant.hover_rotor_speed_N   (holds the height)\n\
Closed loop (quadrotor, as in systems/quadrotor-*.ssd):\n\
  controller.voltage_N      -&gt; Motor_N.voltage\n\
  Motor_N.rotor_speed       -&gt; plant.rotor_speed_N\n\
  Battery.voltage           -&gt; controller.supply_voltage, Motor_N.supply_voltage\n\
  plant.x y z qw qx qy qz vx vy vz p q r -&gt; controller inputs of the same names\n\
  StepReference or MissionPlanner -&gt; controller.x_ref y_ref z_ref psi_ref\n\
  Wind.wind_x wind_y wind_z -&gt; plant.wind_x wind_y wind_z   (or leave the wind at 0)</pre>\n",
    );
    html
}

/// Top view of the rotors (body x forward = up on the page, body y left = left): position,
/// number, and spin (arrow: counter-clockwise seen from above for +1 about an upward axis).
fn rotor_layout_svg(airframe: &multirotor::Airframe) -> String {
    const SIZE: f64 = 360.0;
    let reach = airframe
        .rotors
        .iter()
        .map(|r| r.position_m.x.abs().max(r.position_m.y.abs()) + r.diameter_m / 2.0)
        .fold(1e-3, f64::max);
    let scale = 0.42 * SIZE / reach;
    // Page coordinates: body x up, body y left.
    let page = |x: f64, y: f64| (SIZE / 2.0 - y * scale, SIZE / 2.0 - x * scale);
    let mut svg = format!(
        "<h2>Rotor layout</h2>\n<p>Seen from above, nose up: rotor numbers as in <code>rotor_speed_N</code>; \
the arrow is the sense of rotation seen from above (CCW: spin +1 about an upward axis), the colour the spin \
(blue +1 counter-clockwise, red -1 clockwise about the thrust axis).</p>\n\
<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{SIZE}\" height=\"{SIZE}\" viewBox=\"0 0 {SIZE} {SIZE}\" role=\"img\" aria-label=\"rotor layout\">\n\
<line x1=\"{c}\" y1=\"{c}\" x2=\"{c}\" y2=\"20\" stroke=\"#888\" marker-end=\"url(#a)\"/><text x=\"{tx}\" y=\"16\" font-size=\"12\">x (nose)</text>\n\
<defs><marker id=\"a\" viewBox=\"0 0 10 10\" refX=\"5\" refY=\"5\" markerWidth=\"6\" markerHeight=\"6\" orient=\"auto-start-reverse\"><path d=\"M0,0 L10,5 L0,10 z\"/></marker></defs>\n",
        c = SIZE / 2.0,
        tx = SIZE / 2.0 + 4.0,
    );
    for (i, rotor) in airframe.rotors.iter().enumerate() {
        let (cx, cy) = page(rotor.position_m.x, rotor.position_m.y);
        let radius = (rotor.diameter_m / 2.0 * scale).max(8.0);
        let sign = rotor.spin.sign();
        let colour = if sign > 0.0 { "#1f5fbf" } else { "#bf1f1f" };
        // Sense seen from above: the spin about the axis, flipped when the axis points down;
        // a horizontal axis (a pusher) is drawn without a sense.
        let from_above = sign * rotor.axis.z.signum();
        svg.push_str(&format!(
            "<line x1=\"{c}\" y1=\"{c}\" x2=\"{cx:.1}\" y2=\"{cy:.1}\" stroke=\"#444\" stroke-width=\"3\"/>\n\
<circle cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"{radius:.1}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"/>\n\
<text x=\"{cx:.1}\" y=\"{ty:.1}\" font-size=\"14\" text-anchor=\"middle\">{n}</text>\n",
            c = SIZE / 2.0,
            ty = cy + 5.0,
            n = i + 1,
        ));
        if rotor.axis.z.abs() > 1e-9 {
            // An arc over the top of the disc with an arrow head in the sense of rotation:
            // on the page (y down) counter-clockwise seen from above runs right to left.
            let (start, end) = if from_above > 0.0 {
                (cx + radius * 0.7, cx - radius * 0.7)
            } else {
                (cx - radius * 0.7, cx + radius * 0.7)
            };
            let sweep = if from_above > 0.0 { 0 } else { 1 };
            svg.push_str(&format!(
                "<path d=\"M{start:.1},{y:.1} A{r:.1},{r:.1} 0 0 {sweep} {end:.1},{y:.1}\" fill=\"none\" stroke=\"{colour}\" marker-end=\"url(#a)\"/>\n\
<text x=\"{cx:.1}\" y=\"{ly:.1}\" font-size=\"11\" text-anchor=\"middle\" fill=\"{colour}\">{label}</text>\n",
                y = cy - radius * 0.7,
                r = radius * 0.99,
                ly = cy + radius + 13.0,
                label = if from_above > 0.0 { "CCW" } else { "CW" },
            ));
        } else {
            svg.push_str(&format!(
                "<text x=\"{cx:.1}\" y=\"{ly:.1}\" font-size=\"11\" text-anchor=\"middle\" fill=\"{colour}\">pusher, spin {sign:+}</text>\n",
                ly = cy + radius + 13.0,
            ));
        }
    }
    svg.push_str("</svg>\n");
    svg
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant_html(identifier: &str) -> String {
        let registry = multirotor_fmus::registered_models();
        let definition = registry
            .models()
            .find(|d| d.info.model_identifier == identifier)
            .expect("registered");
        index_html(definition)
    }

    #[test]
    fn plant_documentation_gives_the_trim_the_rotor_layout_and_a_wiring() {
        for (identifier, preset) in [("Quadrotor", "syma-x5c"), ("SixMotor", "six-motor")] {
            let html = plant_html(identifier);
            let vehicle = multirotor::Preset::shipped(preset)
                .unwrap()
                .build()
                .unwrap();
            let trim = multirotor::trim::hover(&vehicle).unwrap();
            for (i, w) in trim.rotor_speeds_rad_s.iter().enumerate() {
                assert!(
                    html.contains(&format!("<tr><td>{}</td><td>{w}</td>", i + 1)),
                    "{identifier}: rotor {} trim {w} missing",
                    i + 1
                );
            }
            let svg = &html[html.find("<svg").expect("svg")..html.find("</svg>").unwrap()];
            let rotors = vehicle.airframe.rotor_count();
            assert_eq!(svg.matches("<circle").count(), rotors, "{identifier}");
            for n in 1..=rotors {
                assert!(
                    svg.contains(&format!(">{n}</text>")),
                    "{identifier}: number {n}"
                );
            }
            // Spins: the colours and senses follow the airframe data.
            let ccw = vehicle
                .airframe
                .rotors
                .iter()
                .filter(|r| r.spin.sign() > 0.0)
                .count();
            assert_eq!(svg.matches("stroke=\"#1f5fbf\" stroke-width").count(), ccw);
            assert_eq!(
                svg.matches("stroke=\"#bf1f1f\" stroke-width").count(),
                rotors - ccw
            );
            assert!(html.contains("hover_rotor_speed_N"), "{identifier}");
            assert!(html.contains("<h2>Example wiring</h2>"), "{identifier}");
        }
        assert!(!plant_html("Motor").contains("<svg"));
    }

    #[test]
    fn a_per_vehicle_plant_documents_its_vehicle_and_the_precedence() {
        let html = plant_html("Quadrotor_crazyflie21_brushed");
        assert!(html.contains("Newton-Euler"), "the plant's equations");
        assert!(html.contains("<h2>Hover trim (crazyflie21-brushed)</h2>"));
        let vehicle = multirotor::Preset::shipped("crazyflie21-brushed")
            .unwrap()
            .build()
            .unwrap();
        let w = multirotor::trim::hover(&vehicle)
            .unwrap()
            .rotor_speeds_rad_s[0];
        assert!(html.contains(&format!("<tr><td>1</td><td>{w}</td>")));
        assert!(html.contains("numbers of <code>crazyflie21-brushed</code>"));
        assert!(plant_html("Motor").contains("<h2>Parameters and the preset</h2>"));
        assert!(!plant_html("Wind").contains("<h2>Parameters and the preset</h2>"));
    }

    #[test]
    fn a_strict_positive_minimum_reads_as_greater_than_zero() {
        let html = plant_html("Quadrotor");
        assert!(html.contains("<td>&gt; 0</td>"));
        assert!(!html.contains("22250738585072014"));
    }
}

//! From the raw TOML structures to a [`RobotSpec`]: name resolution and local checks.

use super::expr::{Scope, parse_expr};
use super::raw::{Pair, RawModel, Text};
use super::{Actuator, Body, Expr, Hzd, Impact, Mass, Parameter, Point, PointRef, RobotSpec, SourceMap, Spans, SpecError};
use std::collections::HashMap;

const RESERVED: &[&str] = &["pi", "PI", "sin", "cos", "sqrt", "ground"];

pub(super) fn validate(text: &str, file: &str) -> Result<RobotSpec, SpecError> {
    let source = SourceMap::new(file, text);
    let raw: RawModel = toml::from_str(text).map_err(|e| {
        let offset = e.span().map_or(0, |s| s.start);
        source.error_at(offset, e.message().trim_end())
    })?;
    Checker { source }.check(raw)
}

struct Checker {
    source: SourceMap,
}

impl Checker {
    fn err(&self, t: &Text, message: impl std::fmt::Display) -> SpecError {
        self.source.error(&t.span(), message)
    }

    fn identifier(&self, t: &Text, what: &str) -> Result<String, SpecError> {
        let name = t.get_ref();
        let mut chars = name.chars();
        let valid = chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
            && syn::parse_str::<syn::Ident>(name).is_ok();
        if !valid {
            return Err(self.err(t, format!("{what} `{name}` is not a valid identifier (letters, digits, `_`; not a Rust keyword)")));
        }
        if RESERVED.contains(&name.as_str()) {
            return Err(self.err(t, format!("{what} `{name}` is a reserved name")));
        }
        Ok(name.clone())
    }

    fn expr(&self, t: &Text, scope: &Scope<'_>) -> Result<Expr, SpecError> {
        parse_expr(t.get_ref(), &t.span(), scope, &self.source)
    }

    /// An expression that must not depend on the configuration (a mass, gravity).
    fn constant_expr(&self, t: &Text, scope: &Scope<'_>, what: &str) -> Result<Expr, SpecError> {
        let e = self.expr(t, scope)?;
        if e.mentions_coordinates() {
            return Err(self.err(t, format!("{what} `{}` must not depend on the coordinates", t.get_ref())));
        }
        Ok(e)
    }

    fn pair(&self, p: &Pair, scope: &Scope<'_>) -> Result<[Expr; 2], SpecError> {
        match p.get_ref().as_slice() {
            [x, y] => Ok([self.expr(x, scope)?, self.expr(y, scope)?]),
            _ => Err(self.source.error(&p.span(), "a point is a pair of expressions [\"x\", \"y\"]")),
        }
    }

    fn check(self, raw: RawModel) -> Result<RobotSpec, SpecError> {
        let name = self.identifier(&raw.name, "robot name")?;

        let mut coordinates = Vec::new();
        for c in raw.coordinates.get_ref() {
            let n = self.identifier(c, "coordinate")?;
            if coordinates.contains(&n) {
                return Err(self.err(c, format!("coordinate `{n}` is listed twice")));
            }
            coordinates.push(n);
        }
        if coordinates.is_empty() {
            return Err(self.source.error(&raw.coordinates.span(), "a robot needs at least one coordinate"));
        }

        let mut entries: Vec<_> = raw.parameters.iter().collect();
        entries.sort_by_key(|(k, _)| k.span().start);
        let mut parameters = Vec::new();
        for (key, value) in entries {
            let n = self.identifier(key, "parameter")?;
            if coordinates.contains(&n) {
                return Err(self.err(key, format!("parameter `{n}` has the name of a coordinate")));
            }
            if !value.get_ref().is_finite() {
                return Err(self.source.error(&value.span(), format!("parameter `{n}` must be a finite number")));
            }
            parameters.push(Parameter { name: n, default: *value.get_ref() });
        }
        let parameter_names: Vec<String> = parameters.iter().map(|p| p.name.clone()).collect();
        let defaults: Vec<f64> = parameters.iter().map(|p| p.default).collect();
        let scope = Scope { parameters: &parameter_names, coordinates: &coordinates };

        let (bodies, body_spans, mass_spans) = self.bodies(&raw, &scope, &defaults)?;
        let names: HashMap<&str, usize> = bodies.iter().enumerate().map(|(i, b)| (b.name.as_str(), i)).collect();
        let point = |t: &Text| self.point_ref(t, &bodies, &names);

        let gravity = self.constant_expr(&raw.gravity.get_ref().g, &scope, "gravity")?;
        let contact = raw.contact.get_ref();
        let stance_foot = point(&contact.stance_foot)?;
        let swing_foot = point(&contact.swing_foot)?;
        if stance_foot == swing_foot {
            return Err(self.err(&contact.swing_foot, "the swing foot must differ from the stance foot"));
        }
        let hip = contact.hip.as_ref().map(point).transpose()?;

        let mut actuators = Vec::new();
        let mut actuator_spans = Vec::new();
        for a in &raw.actuators {
            let n = self.identifier(&a.name, "actuator")?;
            if actuators.iter().any(|x: &Actuator| x.name == n) {
                return Err(self.err(&a.name, format!("actuator `{n}` is listed twice")));
            }
            actuators.push(Actuator { name: n, angle: self.expr(&a.angle, &scope)? });
            actuator_spans.push(a.angle.span());
        }

        let impact = self.impact(&raw, &names, &coordinates)?;
        let (hzd, hzd_spans) = match &raw.hzd {
            None => (None, None),
            Some(h) => {
                let h = h.get_ref();
                let phase = self.expr(&h.phase, &scope)?;
                let outputs = h.outputs.get_ref().iter().map(|o| self.expr(o, &scope)).collect::<Result<Vec<_>, _>>()?;
                if outputs.is_empty() {
                    return Err(self.source.error(&h.outputs.span(), "[hzd] needs at least one output"));
                }
                let spans = (h.phase.span(), h.outputs.get_ref().iter().map(|o| o.span()).collect());
                (Some(Hzd { phase, outputs }), Some(spans))
            }
        };

        let spans = Spans {
            bodies: body_spans,
            masses: mass_spans,
            stance_foot: contact.stance_foot.span(),
            swing_foot: contact.swing_foot.span(),
            impact: raw.impact.span(),
            actuators: actuator_spans,
            coordinates: raw.coordinates.span(),
            gravity: raw.gravity.get_ref().g.span(),
            hzd: hzd_spans,
        };
        Ok(RobotSpec {
            name,
            coordinates,
            parameters,
            bodies,
            gravity,
            stance_foot,
            swing_foot,
            hip,
            actuators,
            impact,
            hzd,
            source: self.source,
            spans,
        })
    }

    /// Bodies in topological order (parents first), with their spans.
    #[allow(clippy::type_complexity)]
    fn bodies(
        &self,
        raw: &RawModel,
        scope: &Scope<'_>,
        defaults: &[f64],
    ) -> Result<(Vec<Body>, Vec<std::ops::Range<usize>>, Vec<Vec<std::ops::Range<usize>>>), SpecError> {
        let list = raw.bodies.get_ref();
        if list.is_empty() {
            return Err(self.source.error(&raw.bodies.span(), "a robot needs at least one body"));
        }
        let mut index: HashMap<String, usize> = HashMap::new();
        for (i, b) in list.iter().enumerate() {
            let n = self.identifier(&b.name, "body")?;
            if index.insert(n.clone(), i).is_some() {
                return Err(self.err(&b.name, format!("body `{n}` is defined twice")));
            }
        }
        // Parent of each body in file order: None for the ground, else (body, point name).
        let mut parents: Vec<Option<(usize, String)>> = Vec::new();
        for b in list {
            let text = b.parent.get_ref();
            if text == "ground" {
                parents.push(None);
                continue;
            }
            let Some((body, point)) = text.split_once('.') else {
                return Err(self.err(&b.parent, format!("parent `{text}` must be \"ground\" or \"<body>.<point>\"")));
            };
            let Some(&p) = index.get(body) else {
                let hint = super::did_you_mean(body, index.keys().map(String::as_str));
                return Err(self.err(&b.parent, format!("parent `{text}`: no body is named `{body}`{hint}")));
            };
            if !list[p].points.keys().any(|k| k.get_ref() == point) {
                let hint = super::did_you_mean(point, list[p].points.keys().map(|k| k.get_ref().as_str()));
                return Err(self.err(&b.parent, format!("parent `{text}`: body `{body}` has no point `{point}`{hint}")));
            }
            parents.push(Some((p, point.to_owned())));
        }
        // Topological order by depth-first search; a body met again on the current path closes a cycle.
        let mut order = Vec::with_capacity(list.len());
        let mut state = vec![0u8; list.len()]; // 0 new, 1 on path, 2 done
        for start in 0..list.len() {
            let mut path = Vec::new();
            let mut at = Some(start);
            while let Some(i) = at {
                match state[i] {
                    2 => break,
                    1 => {
                        return Err(self.err(&list[i].parent, format!("body `{}` is part of a cycle of parents", list[i].name.get_ref())));
                    }
                    _ => {}
                }
                state[i] = 1;
                path.push(i);
                at = parents[i].as_ref().map(|(p, _)| *p);
            }
            for &i in path.iter().rev() {
                state[i] = 2;
                order.push(i);
            }
        }
        let mut new_index = vec![0; list.len()];
        for (new, &old) in order.iter().enumerate() {
            new_index[old] = new;
        }

        let mut bodies = Vec::with_capacity(list.len());
        let mut body_spans = Vec::new();
        let mut mass_spans = Vec::new();
        for &old in &order {
            let b = &list[old];
            let mut points = Vec::new();
            for (name, at) in &b.points {
                let n = self.identifier(name, "point")?;
                points.push(Point { name: n, at: self.pair(at, scope)? });
            }
            let mut masses = Vec::new();
            let mut spans = Vec::new();
            for m in &b.masses {
                let raw_mass = m.get_ref();
                let mass = self.constant_expr(&raw_mass.mass, scope, "mass")?;
                let value = mass.eval(defaults, &[]);
                if value.is_nan() || value <= 0.0 {
                    return Err(self.err(
                        &raw_mass.mass,
                        format!("mass `{}` is {value} with the default parameters; a mass must be positive", raw_mass.mass.get_ref()),
                    ));
                }
                let inertia = match &raw_mass.inertia {
                    None => None,
                    Some(t) => {
                        let e = self.constant_expr(t, scope, "inertia")?;
                        let value = e.eval(defaults, &[]);
                        if value.is_nan() || value < 0.0 {
                            return Err(self.err(
                                t,
                                format!("inertia `{}` is {value} with the default parameters; it must not be negative", t.get_ref()),
                            ));
                        }
                        Some(e)
                    }
                };
                masses.push(Mass { mass, at: self.pair(&raw_mass.at, scope)?, inertia });
                spans.push(m.span());
            }
            let parent = parents[old].as_ref().map(|(p, point)| PointRef {
                body: new_index[*p],
                point: list[*p].points.keys().position(|k| k.get_ref() == point).unwrap_or(0),
            });
            bodies.push(Body { name: b.name.get_ref().clone(), parent, angle: self.expr(&b.angle, scope)?, points, masses });
            body_spans.push(b.name.span());
            mass_spans.push(spans);
        }
        Ok((bodies, body_spans, mass_spans))
    }

    fn point_ref(&self, t: &Text, bodies: &[Body], names: &HashMap<&str, usize>) -> Result<PointRef, SpecError> {
        let text = t.get_ref();
        let Some((body, point)) = text.split_once('.') else {
            return Err(self.err(t, format!("`{text}` must be \"<body>.<point>\"")));
        };
        let Some(&b) = names.get(body) else {
            let hint = super::did_you_mean(body, names.keys().copied());
            return Err(self.err(t, format!("`{text}`: no body is named `{body}`{hint}")));
        };
        let Some(p) = bodies[b].points.iter().position(|x| x.name == point) else {
            let hint = super::did_you_mean(point, bodies[b].points.iter().map(|x| x.name.as_str()));
            return Err(self.err(t, format!("`{text}`: body `{body}` has no point `{point}`{hint}")));
        };
        Ok(PointRef { body: b, point: p })
    }

    fn impact(&self, raw: &RawModel, names: &HashMap<&str, usize>, coordinates: &[String]) -> Result<Impact, SpecError> {
        let impact = raw.impact.get_ref();
        match (&impact.swap, &impact.relabel) {
            (Some(swap), None) => {
                let mut pairs = Vec::new();
                let mut seen = Vec::new();
                for pair in swap.get_ref() {
                    let [a, b] = pair.get_ref().as_slice() else {
                        return Err(self.source.error(&pair.span(), "each swap is a pair of body names [\"a\", \"b\"]"));
                    };
                    let find = |t: &Text| {
                        names.get(t.get_ref().as_str()).copied().ok_or_else(|| {
                            let hint = super::did_you_mean(t.get_ref(), names.keys().copied());
                            self.err(t, format!("no body is named `{}`{hint}", t.get_ref()))
                        })
                    };
                    let (ia, ib) = (find(a)?, find(b)?);
                    if ia == ib || seen.contains(&ia) || seen.contains(&ib) {
                        return Err(self.source.error(&pair.span(), "each body may appear in one swap pair only, and not with itself"));
                    }
                    seen.extend([ia, ib]);
                    pairs.push((ia, ib));
                }
                Ok(Impact::Swap(pairs))
            }
            (None, Some(rows)) => {
                let n = coordinates.len();
                let matrix: Vec<Vec<f64>> = rows.get_ref().iter().map(|r| r.get_ref().iter().map(|x| *x.get_ref()).collect()).collect();
                if matrix.len() != n || matrix.iter().any(|r| r.len() != n) {
                    return Err(self.source.error(&rows.span(), format!("relabel must be a {n} x {n} matrix (one row per coordinate)")));
                }
                Ok(Impact::Relabel(matrix))
            }
            _ => Err(self.source.error(&raw.impact.span(), "[impact] needs exactly one of `swap` or `relabel`")),
        }
    }
}

//! `POST /api/basin`: a small slice of a gait's basin of attraction, streamed as it fills in
//! (`application/x-ndjson`, one JSON object per line): first the slice (`started`), then the
//! cells of each row as soon as they are walked (`cells`, each as in `basin.cells.jsonl` of
//! `biped robustness basin`), last `done` with the fraction and counts, or `error` when the
//! work was stopped (the tab's newer request, the time limit) or failed midway.

use super::{Body, GainsIn, HzdWalk, client_id, count, recovery};
use crate::error::ApiError;
use crate::state::AppState;
use axum::body::Bytes;
use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};
use biped::robustness::{SlicePart, SliceRequest, cell_record, class_name};
use biped_runtime::robustness::Class;
use serde::Deserialize;
use serde_json::{Value, json};
use std::ops::ControlFlow;
use std::sync::Arc;

/// A slice as the page asks for it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BasinRequest {
    model: String,
    /// The gait file's JSON.
    gait: Value,
    /// Output gains; the gait file's when left out.
    gains: Option<GainsIn>,
    /// Ground slope (rad, downhill positive); the gait file's when it names one.
    slope: Option<f64>,
    /// Two entries of `[q; dq]` by name (`q1`, `dq1`, ...); `["dq1", "q1"]` when left out.
    axes: Option<[String; 2]>,
    /// Their ranges `[[lo, hi], [lo, hi]]`; the fixed point's values +- 20 % (at least
    /// +- 0.1) when left out.
    ranges: Option<[[f64; 2]; 2]>,
    /// Cells along each axis (each 1 to 48; `[16, 16]` when left out).
    grid: Option<[usize; 2]>,
    /// Steps each start walks at most (50).
    steps: Option<usize>,
    /// Converged within this fraction of `1 + |x*|` of the fixed point (1e-3).
    tolerance: Option<f64>,
    /// Friction coefficient for the ground's checks.
    mu: Option<f64>,
    /// The tab asking.
    client: Option<String>,
}

/// The most cells along an axis: a slice the page fills in within seconds.
const MAX_GRID: usize = 48;

pub(crate) async fn basin(State(state): State<Arc<AppState>>, Body(request): Body<BasinRequest>) -> Result<Response, ApiError> {
    let client = client_id(request.client.as_deref())?.map(str::to_owned);
    let model = state.entry(&request.model)?.model.clone();
    let walk = HzdWalk::checked(&model, request.gait, request.gains, request.slope)?;
    let names = request.axes.unwrap_or_else(|| ["dq1".to_owned(), "q1".to_owned()]);
    let entry = |k: usize| model.state_entry(&names[k]).map_err(|e| ApiError::BadRequest(format!("`axes`: {e}")));
    let axes = [entry(0)?, entry(1)?];
    if axes[0] == axes[1] {
        return Err(ApiError::BadRequest(format!("`axes` must name two different entries, got {} twice", names[0])));
    }
    let ranges = match request.ranges {
        None => None,
        Some(r) => {
            for (k, [lo, hi]) in r.iter().enumerate() {
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(ApiError::BadRequest(format!("`ranges[{k}]` must be two finite numbers, the first below the second")));
                }
            }
            Some([(r[0][0], r[0][1]), (r[1][0], r[1][1])])
        }
    };
    let [columns, rows] = request.grid.unwrap_or([16, 16]);
    let grid = [count("grid[0]", Some(columns), 1..=MAX_GRID, 16)?, count("grid[1]", Some(rows), 1..=MAX_GRID, 16)?];
    let config = recovery(request.steps, request.tolerance, request.mu, 50)?;
    let slice = SliceRequest { axes, ranges, grid, config, part: grid[0] };
    let (lines, mut receiver) = tokio::sync::mpsc::channel::<Result<Value, ApiError>>(4);
    state
        .pool
        .spawn(client.as_deref(), move |stopped| {
            let send = |line: Result<Value, ApiError>| lines.blocking_send(line).is_ok();
            let parameters = match model.parameters(&[]) {
                Ok(p) => p,
                Err(e) => {
                    send(Err(ApiError::from_library(&e)));
                    return;
                }
            };
            let mut counts = [0usize; 3];
            let mut observe = |part: SlicePart<'_>| {
                if stopped().is_some() {
                    return ControlFlow::Break(());
                }
                let line = match part {
                    SlicePart::Started { ranges, centre } => json!({
                        "started": true,
                        "model": model.name(),
                        "slope": walk.slope,
                        "axes": names,
                        "ranges": [[ranges[0].0, ranges[0].1], [ranges[1].0, ranges[1].1]],
                        "grid": grid,
                        "fixed_point": [centre.0, centre.1],
                        "steps": config.steps,
                        "tolerance": config.tolerance,
                    }),
                    SlicePart::Cells(cells) => {
                        for cell in cells {
                            counts[cell.verdict.class() as usize] += 1;
                        }
                        json!({ "cells": cells.iter().map(cell_record).collect::<Vec<_>>() })
                    }
                };
                if send(Ok(line)) { ControlFlow::Continue(()) } else { ControlFlow::Break(()) }
            };
            let end = match model.basin_in_parts(&parameters, walk.slope, walk.walker(), &slice, &mut observe) {
                Ok(ControlFlow::Continue(basin)) => {
                    let classes = [Class::Converged, Class::Failed, Class::Neither];
                    let counts: serde_json::Map<String, Value> =
                        classes.iter().map(|&c| (class_name(c).to_owned(), counts[c as usize].into())).collect();
                    Ok(json!({ "done": true, "fraction": basin.fraction, "counts": counts }))
                }
                Ok(ControlFlow::Break(())) => Err(stopped().unwrap_or(ApiError::Superseded)),
                Err(e) => Err(ApiError::from_library(&e)),
            };
            send(end);
        })
        .await?;
    // The first line decides the status: a slice that cannot start is a plain 4xx.
    let first = match receiver.recv().await {
        Some(Ok(line)) => line,
        Some(Err(e)) => return Err(e),
        None => return Err(ApiError::Unprocessable("the basin stopped before it started".into())),
    };
    let line = |value: Value| Ok::<_, std::convert::Infallible>(Bytes::from(format!("{value}\n")));
    let rest = futures_util::stream::unfold(receiver, move |mut receiver| async move {
        let next = receiver.recv().await?;
        let value = match next {
            Ok(value) => value,
            Err(e) => json!({ "error": { "kind": e.kind(), "message": e.to_string() } }),
        };
        Some((line(value), receiver))
    });
    let stream = futures_util::StreamExt::chain(futures_util::stream::iter([line(first)]), rest);
    Ok(([(header::CONTENT_TYPE, "application/x-ndjson")], axum::body::Body::from_stream(stream)).into_response())
}

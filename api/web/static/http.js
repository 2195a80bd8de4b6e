// HTTP: the calls to the API of the server that serves the page (the token as a bearer), and
// following a job until it ends.

import { el } from "./page.js";

export const NDJSON = "application/x-ndjson";

// accept: the Accept header (default: JSON or SVG); a JSON-lines answer comes back as a list of rows
export async function api(method, path, body, accept) {
  const headers = { Accept: accept || "application/json, image/svg+xml" };
  const token = el.token.value.trim();
  if (token) headers.Authorization = "Bearer " + token;
  // every POST is JSON, also an empty one (the server refuses others: no cross-site form posts)
  if (body !== undefined || method === "POST") headers["Content-Type"] = "application/json";
  let response;
  try {
    response = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  } catch (err) {
    return { ok: false, status: 0, data: { detail: "the server did not answer (" + err.message + ")", errors: [] } };
  }
  const type = response.headers.get("Content-Type") || "";
  let data;
  if (type.includes(NDJSON)) {
    try {
      data = (await response.text()).split("\n").filter((line) => line.trim()).map((line) => JSON.parse(line));
    } catch (err) {
      data = { detail: "unreadable answer: " + err.message, errors: [] };
    }
  } else if (type.includes("json")) {
    try {
      data = await response.json();
    } catch (err) {
      data = { detail: "unreadable answer: " + err.message, errors: [] };
    }
  } else {
    data = await response.text();
  }
  if (!response.ok && (typeof data !== "object" || data === null)) {
    data = { detail: "HTTP " + response.status + ": " + String(data).slice(0, 300), errors: [] };
  }
  return { ok: response.ok, status: response.status, data };
}

const POLL_MS = [150, 250, 400, 600, 800, 1000]; // a job's poll interval grows to one second

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

// poll a job until it ends (the interval grows to a second), ``tick(job)`` at each record:
// {job} its last record, or {failed, job} with the answer that stopped the following
export async function pollJob(job, tick) {
  let polls = 0;
  let misses = 0;
  while (job.status === "queued" || job.status === "running") {
    tick(job);
    await sleep(POLL_MS[Math.min(polls++, POLL_MS.length - 1)]);
    const polled = await api("GET", job.links.self);
    if (!polled.ok) {
      if ((polled.status === 0 || polled.status === 503) && ++misses < 5) continue; // a passing hiccup
      return { failed: polled, job };
    }
    misses = 0;
    job = polled.data;
  }
  tick(job);
  return { job };
}

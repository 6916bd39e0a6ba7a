// Unpacks an episode's details (gzip + base64 inside the page) when it is opened, and steps through the
// primitive trees with a slider. No network: everything is in this file.
(function () {
  "use strict";
  async function inflate(b64) {
    const bin = atob(b64);
    const bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
    return await new Response(stream).text();
  }
  function initTrees(root) {
    root.querySelectorAll(".treeview").forEach(function (tv) {
      const frames = tv.querySelectorAll(".tv-frame");
      const range = tv.querySelector("input[type=range]");
      const label = tv.querySelector(".tv-lbl");
      if (!frames.length || !range) return;
      function show(i) {
        i = Math.max(0, Math.min(frames.length - 1, i | 0));
        frames.forEach(function (f, j) { f.hidden = j !== i; });
        range.value = String(i);
        label.textContent = "change " + (i + 1) + " of " + frames.length + " · " + (frames[i].dataset.cap || "");
      }
      range.addEventListener("input", function () { show(+range.value); });
      tv.showFrame = show;
      show(+range.value);
    });
    root.querySelectorAll("a[data-frame]").forEach(function (a) {
      a.addEventListener("click", function (e) {
        e.preventDefault();
        const tv = root.querySelector(".treeview");
        if (tv && tv.showFrame) { tv.showFrame(+a.dataset.frame); tv.scrollIntoView({ block: "nearest" }); }
      });
    });
  }
  async function fill(d) {
    if (d.dataset.filled) return;
    const z = d.querySelector("script.z");
    const body = d.querySelector(".ep-body");
    if (!z || !body) return;
    d.dataset.filled = "1";
    try {
      body.innerHTML = await inflate(z.textContent.trim());
      initTrees(body);
    } catch (err) {
      body.textContent = "This browser cannot unpack the episode (it needs DecompressionStream): " + err;
    }
  }
  const episodes = Array.prototype.slice.call(document.querySelectorAll("details.episode"));
  episodes.forEach(function (d) {
    d.addEventListener("toggle", function () { if (d.open) fill(d); });
  });
  // #ep-STEM opens that episode; #focus-ep-STEM or ?focus=ep-STEM shows it alone (a link to one episode, or
  // a screenshot: headless Chromium paints nothing after scrolling to a fragment).
  function fromHash() {
    const query = new URLSearchParams(location.search).get("focus");
    let id = query || decodeURIComponent(location.hash.slice(1));
    const focus = !!query || id.indexOf("focus-") === 0;
    if (!query && focus) id = id.slice(6);
    const el = id ? document.getElementById(id) : null;
    if (el && el.matches("details.episode")) {
      el.open = true;
      if (focus) { document.body.classList.add("focus"); el.classList.add("focused"); }
      return el;
    }
    return null;
  }
  window.addEventListener("hashchange", fromHash);
  const target = fromHash() || document.querySelector("details.episode[data-example]");
  const ready = [];
  if (target) { target.open = true; ready.push(fill(target)); }
  Promise.all(ready).then(function () {
    document.body.dataset.ready = "1";
    if (target && location.hash && !document.body.classList.contains("focus")) target.scrollIntoView();
  });
})();

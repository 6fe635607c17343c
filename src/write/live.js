// report.html's live view (src/write/html.rs, write_live): X_ITE, served by `lumatlas view`,
// shows the bake's scenes. Plain script, no modules: the page also opens from disk.
(function () {
  "use strict";
  const live = document.getElementById("live");
  if (!/^https?:$/.test(location.protocol)) return;
  const scenes = JSON.parse(live.dataset.scenes);
  live.innerHTML = '<p><span id="live-scenes"></span> viewpoint <select id="live-views">' +
    '</select> <span id="live-status"></span></p>' +
    '<x3d-canvas id="live-canvas" splashScreen="false" notifications="false" ' +
    'style="display:block;width:960px;height:720px;max-width:100%;outline:1px solid #999">' +
    '</x3d-canvas><p>Drag to look around, wheel to move; the canvas’s menu (right click) ' +
    'has more. X_ITE, a web VRML97/X3D and glTF browser (MIT), is served with lumatlas.</p>';
  const status = document.getElementById("live-status");
  const select = document.getElementById("live-views");
  let views = [];
  function viewpoints(nodes, found) {
    for (const node of nodes) {
      if (!node) continue;
      // X_ITE lists a glTF scene's cameras twice: where they are, and in a group of its own.
      if (/Viewpoint$/.test(node.getNodeTypeName()) && !found.some(f => f.equals(node)))
        found.push(node);
      for (const field of node.getFieldDefinitions()) {
        if (field.name === "children") viewpoints(node.children, found);
      }
    }
    return found;
  }
  function show(scene) {
    const browser = document.getElementById("live-canvas").browser;
    live.dataset.state = "loading";
    live.dataset.scene = scene.file;
    status.textContent = "loading " + scene.file + "…";
    for (const b of document.querySelectorAll("#live-scenes button"))
      b.disabled = b.dataset.file === scene.file;
    browser.loadURL(new X3D.MFString(scene.file)).then(() => {
      views = viewpoints(browser.currentScene.rootNodes, []);
      select.innerHTML = "";
      views.forEach((v, i) => select.add(new Option(v.description || "view " + (i + 1), i)));
      status.textContent = scene.file + ": " + views.length + " viewpoints";
      live.dataset.state = "loaded";
    }, error => {
      status.textContent = scene.file + ": " + error;
      live.dataset.state = "failed";
      console.error("live view: " + scene.file + ": " + error);
    });
  }
  select.addEventListener("change", () => {
    const view = views[Number(select.value)];
    if (view) view.set_bind = true;
  });
  const script = document.createElement("script");
  script.src = "_x_ite/x_ite.min.js";
  script.onload = () => {
    const buttons = document.getElementById("live-scenes");
    for (const scene of scenes) {
      const b = document.createElement("button");
      b.textContent = scene.label + " (" + scene.file + ")";
      b.dataset.file = scene.file;
      b.addEventListener("click", () => show(scene));
      buttons.append(b, " ");
    }
    show(scenes[0]);
  };
  script.onerror = () => {
    live.dataset.state = "failed";
    status.textContent = "X_ITE did not load";
    console.error("live view: X_ITE did not load");
  };
  document.head.append(script);
})();

// Static questionnaire for the talking-head user study (paper 4.4).
// Reads the design embedded in the page, orders the items per respondent with a
// deterministic PRNG (FNV-1a hash of "design_id\nrespondent_id" seeding mulberry32;
// mirrored by talkinghead.questionnaire.presentation_order), records the answers in
// memory and saves them as a JSON file through a Blob download link.
(function () {
  "use strict";

  var design = JSON.parse(document.getElementById("th-design").textContent);
  var SIDES = ["L", "R"];
  var SIDE_NAMES = { L: "Left", R: "Right" };

  function fnv1a(text) {
    var bytes = new TextEncoder().encode(text);
    var h = 0x811c9dc5;
    for (var i = 0; i < bytes.length; i++) {
      h ^= bytes[i];
      h = Math.imul(h, 0x01000193) >>> 0;
    }
    return h >>> 0;
  }

  function mulberry32(seed) {
    var a = seed >>> 0;
    return function () {
      a = (a + 0x6d2b79f5) >>> 0;
      var t = Math.imul(a ^ (a >>> 15), 1 | a);
      t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
      return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
    };
  }

  function shuffled(list, rand) {
    var a = list.slice();
    for (var i = a.length - 1; i > 0; i--) {
      var j = Math.floor(rand() * (i + 1));
      var tmp = a[i];
      a[i] = a[j];
      a[j] = tmp;
    }
    return a;
  }

  // Silent items (part i) always come before the pairs with voice (parts ii-iv):
  // hearing a sentence first would give away the emotion of its silent video.
  function presentationOrder(respondentId) {
    var rand = mulberry32(fnv1a(design.design_id + "\n" + respondentId));
    var silent = design.items.filter(function (it) { return it.kind === "emotion"; });
    var pairs = design.items.filter(function (it) { return it.kind === "pair"; });
    return shuffled(silent, rand).concat(shuffled(pairs, rand));
  }

  var state = { respondentId: null, region: "", started: null, order: [], index: 0,
    answers: {}, saved: false };

  function el(tag, attrs, text) {
    var node = document.createElement(tag);
    if (attrs) {
      Object.keys(attrs).forEach(function (k) { node.setAttribute(k, attrs[k]); });
    }
    if (text !== undefined) { node.textContent = text; }
    return node;
  }

  function videoElement(name, muted) {
    var v = el("video", { src: design.video_dir + "/" + name, controls: "", preload: "auto",
      playsinline: "" });
    if (muted) { v.muted = true; v.setAttribute("muted", ""); }
    return v;
  }

  function radio(name, value, checked, labelText, onChange) {
    var label = el("label");
    var input = el("input", { type: "radio", name: name, value: String(value) });
    input.checked = checked;
    input.addEventListener("change", onChange);
    label.appendChild(input);
    label.appendChild(document.createTextNode(" " + labelText));
    return label;
  }

  function answerFor(item) {
    if (!state.answers[item.id]) {
      state.answers[item.id] = item.kind === "emotion" ? { emotion: null }
        : { better: null, compatibility: { L: null, R: null }, naturalness: { L: null, R: null } };
    }
    return state.answers[item.id];
  }

  function missingParts(item) {
    var a = answerFor(item);
    var missing = [];
    if (item.kind === "emotion") {
      if (a.emotion === null) { missing.push("the emotion"); }
      return missing;
    }
    if (a.better === null) { missing.push("which talking head is better"); }
    ["compatibility", "naturalness"].forEach(function (q) {
      SIDES.forEach(function (s) {
        if (a[q][s] === null) { missing.push(q + " of the " + SIDE_NAMES[s].toLowerCase() + " one"); }
      });
    });
    return missing;
  }

  function updateNav() {
    var item = state.order[state.index];
    var missing = missingParts(item);
    var next = document.getElementById("next-btn");
    next.disabled = missing.length > 0;
    next.textContent = state.index === state.order.length - 1 ? "Finish" : "Next";
    document.getElementById("back-btn").disabled = state.index === 0;
    document.getElementById("missing").textContent =
      missing.length ? "Still to answer: " + missing.join(", ") + "." : "";
  }

  function scaleRows(item, question, a) {
    var fs = el("fieldset", { "data-question": question });
    fs.appendChild(el("legend", null, design.questions[question]));
    var anchors = design.scale[question];
    SIDES.forEach(function (side) {
      var row = el("div", { "class": "scale-row" });
      row.appendChild(el("span", { "class": "which" }, SIDE_NAMES[side]));
      row.appendChild(el("span", { "class": "anchor" }, "1 = " + anchors[0]));
      for (var v = 1; v <= design.scale.points; v++) {
        row.appendChild(radio(question + "_" + side, v, a[question][side] === v, String(v),
          (function (val) {
            return function () { a[question][side] = val; updateNav(); };
          })(v)));
      }
      row.appendChild(el("span", { "class": "anchor" }, design.scale.points + " = " + anchors[1]));
      fs.appendChild(row);
    });
    return fs;
  }

  function renderItem() {
    var item = state.order[state.index];
    var box = document.getElementById("item");
    box.textContent = "";
    box.setAttribute("data-item", item.id);
    box.setAttribute("data-kind", item.kind);
    var part = item.kind === "emotion" ? "Part 1 (silent videos)" : "Part 2 (videos with voice)";
    document.getElementById("progress").textContent =
      part + " - question " + (state.index + 1) + " of " + state.order.length;
    var a = answerFor(item);
    if (item.kind === "emotion") {
      var fig = el("div", { "class": "videos" });
      var f = el("figure");
      f.appendChild(videoElement(item.video, true));
      fig.appendChild(f);
      box.appendChild(fig);
      var fs = el("fieldset", { "data-question": "emotion" });
      fs.appendChild(el("legend", null, design.questions.emotion));
      var opts = el("div", { "class": "options" });
      design.emotions.forEach(function (e) {
        opts.appendChild(radio("emotion", e.code, a.emotion === e.code, e.label, function () {
          a.emotion = e.code; updateNav();
        }));
      });
      fs.appendChild(opts);
      box.appendChild(fs);
    } else {
      var vids = el("div", { "class": "videos" });
      SIDES.forEach(function (side) {
        var fg = el("figure");
        fg.appendChild(el("figcaption", null, SIDE_NAMES[side] + " talking head"));
        fg.appendChild(videoElement(side === "L" ? item.left : item.right, false));
        vids.appendChild(fg);
      });
      box.appendChild(vids);
      box.appendChild(el("p", { "class": "hint" },
        "Play each video with sound (one after the other), then answer all three questions."));
      var fb = el("fieldset", { "data-question": "better" });
      fb.appendChild(el("legend", null, design.questions.better));
      var ob = el("div", { "class": "options" });
      SIDES.forEach(function (side) {
        ob.appendChild(radio("better", side, a.better === side, SIDE_NAMES[side], function () {
          a.better = side; updateNav();
        }));
      });
      fb.appendChild(ob);
      box.appendChild(fb);
      box.appendChild(scaleRows(item, "compatibility", a));
      box.appendChild(scaleRows(item, "naturalness", a));
    }
    updateNav();
    window.scrollTo(0, 0);
  }

  function show(screen) {
    ["start-screen", "item-screen", "done-screen"].forEach(function (id) {
      document.getElementById(id).hidden = id !== screen;
    });
  }

  function start() {
    var id = document.getElementById("respondent-id").value.trim();
    var err = document.getElementById("start-error");
    if (!id) {
      err.textContent = "Please enter your respondent id.";
      err.hidden = false;
      return;
    }
    err.hidden = true;
    if (state.respondentId !== id) {
      state.respondentId = id;
      state.order = presentationOrder(id);
      state.answers = {};
      state.index = 0;
      state.started = new Date().toISOString();
    }
    state.region = document.getElementById("region").value;
    show("item-screen");
    renderItem();
  }

  function answerRecords() {
    var records = [];
    state.order.forEach(function (item, i) {
      var a = answerFor(item);
      var pos = i + 1;
      if (item.kind === "emotion") {
        records.push({ item: item.id, position: pos, question: "emotion", stimulus: item.video,
          choice: a.emotion });
        return;
      }
      var stim = { L: item.left, R: item.right };
      records.push({ item: item.id, position: pos, question: "better",
        stimuli: [item.left, item.right], choice: a.better === null ? null : stim[a.better] });
      ["compatibility", "naturalness"].forEach(function (q) {
        SIDES.forEach(function (s) {
          records.push({ item: item.id, position: pos, question: q, stimulus: stim[s],
            rating: a[q][s] });
        });
      });
    });
    return records;
  }

  function answerDocument() {
    return {
      format: "talkinghead-study-answers",
      version: 1,
      design_id: design.design_id,
      respondent_id: state.respondentId,
      region: state.region,
      started: state.started,
      timestamp: new Date().toISOString(),
      order: state.order.map(function (it) { return it.id; }),
      answers: answerRecords()
    };
  }

  function save() {
    var text = JSON.stringify(answerDocument(), null, 1);
    document.getElementById("answers-json").value = text;
    var blob = new Blob([text], { type: "application/json" });
    var link = document.getElementById("download-link");
    if (link.href) { URL.revokeObjectURL(link.href); }
    link.href = URL.createObjectURL(blob);
    var safeId = state.respondentId.replace(/[^A-Za-z0-9_.-]+/g, "_");
    link.download = "answers_" + safeId + ".json";
    link.hidden = false;
    state.saved = true;
    link.click();
  }

  document.getElementById("start-btn").addEventListener("click", start);
  document.getElementById("respondent-id").addEventListener("keydown", function (ev) {
    if (ev.key === "Enter") { start(); }
  });
  document.getElementById("back-btn").addEventListener("click", function () {
    if (state.index > 0) { state.index -= 1; renderItem(); }
  });
  document.getElementById("next-btn").addEventListener("click", function () {
    if (missingParts(state.order[state.index]).length) { return; }
    if (state.index < state.order.length - 1) {
      state.index += 1;
      renderItem();
    } else {
      show("done-screen");
    }
  });
  document.getElementById("save-btn").addEventListener("click", save);
  document.getElementById("review-btn").addEventListener("click", function () {
    show("item-screen");
    renderItem();
  });
  window.addEventListener("beforeunload", function (ev) {
    if (state.respondentId && !state.saved) { ev.preventDefault(); ev.returnValue = ""; }
  });

  // Hooks for the screenshot helper and tests: they only navigate, never answer.
  window.thQuestionnaire = {
    order: function () { return state.order.map(function (it) { return it.id; }); },
    goto: function (index) {
      if (!state.respondentId || index < 0 || index >= state.order.length) { return false; }
      state.index = index;
      show("item-screen");
      renderItem();
      return true;
    }
  };
})();

// finhil report — runs offline. With dygraphs inlined (Debian's libjs-dygraphs), every figure's JSON data block
// becomes an interactive chart: drag to zoom, double-click to reset, hover values in the legend below the chart
// (not over the traces), a checkbox per series; the certified band, horizontal limits and T_settle are drawn
// under the traces. The static SVG stays for print and as the fallback without the library. Then the plots that
// actually rendered are counted (a chart with a drawn canvas, or an SVG trace with a length and a non-empty
// bounding box) and the numbers recorded on <body>, so a headless browser's --dump-dom shows them.
(function () {
  function dashOf(dashed) { return dashed ? [6, 3] : null; }

  function underlay(spec) {
    return function (ctx, area, g) {
      ctx.save();
      var xr = g.xAxisRange();
      function yAt(v) { return g.toDomYCoord(v); }
      if (spec.band) {
        var top = yAt(spec.band.hi), bot = yAt(spec.band.lo);
        ctx.fillStyle = 'rgba(45,164,78,0.12)';
        ctx.fillRect(area.x, Math.min(top, bot), area.w, Math.abs(bot - top));
        ctx.strokeStyle = '#2da44e'; ctx.setLineDash([4, 3]); ctx.lineWidth = 1.5;
        [spec.band.lo, spec.band.hi].forEach(function (v) {
          var y = yAt(v);
          if (y >= area.y && y <= area.y + area.h) { ctx.beginPath(); ctx.moveTo(area.x, y); ctx.lineTo(area.x + area.w, y); ctx.stroke(); }
        });
      }
      (spec.hlines || []).forEach(function (h) {
        if (h.y === null || (spec.logy && !(h.y > 0))) return;
        var y = yAt(h.y);
        ctx.strokeStyle = h.color; ctx.setLineDash([6, 4]); ctx.lineWidth = 1.5;
        ctx.beginPath(); ctx.moveTo(area.x, y); ctx.lineTo(area.x + area.w, y); ctx.stroke();
      });
      if (spec.vline && spec.vline.x >= xr[0] && spec.vline.x <= xr[1]) {
        var x = g.toDomXCoord(spec.vline.x);
        ctx.strokeStyle = '#8250df'; ctx.setLineDash([3, 3]); ctx.lineWidth = 1;
        ctx.beginPath(); ctx.moveTo(x, area.y); ctx.lineTo(x, area.y + area.h); ctx.stroke();
      }
      ctx.restore();
    };
  }

  function build(fig, spec, n) {
    var box = document.createElement('div');
    box.className = 'dyg-box';
    var title = document.createElement('div'); title.className = 'dyg-title'; title.textContent = spec.title;
    var chart = document.createElement('div'); chart.className = 'dyg'; chart.id = 'dyg-' + n;
    var legend = document.createElement('div'); legend.className = 'dyg-legend';
    var toggles = document.createElement('div'); toggles.className = 'dyg-toggles';
    box.appendChild(title); box.appendChild(chart); box.appendChild(legend); box.appendChild(toggles);
    fig.insertBefore(box, fig.firstChild);
    var series = {};
    for (var i = 1; i < spec.labels.length; i++) series[spec.labels[i]] = { strokePattern: dashOf(spec.dashed[i - 1]) };
    var notes = [];
    (spec.hlines || []).forEach(function (h) { notes.push(h.label); });
    if (spec.band) notes.push(spec.band.label);
    if (spec.vline && spec.vline.label) notes.push(spec.vline.label);
    var opts = {
      labels: spec.labels, colors: spec.colors, series: series, xlabel: spec.xlabel, ylabel: spec.ylabel,
      labelsDiv: legend, legend: 'always', labelsSeparateLines: false, connectSeparatedPoints: false,
      strokeWidth: 1.5, underlayCallback: underlay(spec), logscale: !!spec.logy, animatedZooms: false
    };
    if (spec.band && spec.band.sets_range) {
      var lo = spec.band.lo * 1.15, hi = spec.band.hi * 1.15;
      spec.data.forEach(function (r) { for (var k = 1; k < r.length; k++) if (r[k] !== null) { lo = Math.min(lo, r[k]); hi = Math.max(hi, r[k]); } });
      var pad = 0.05 * (hi - lo);
      opts.valueRange = [lo - pad, hi + pad];
    }
    var g = new Dygraph(chart, spec.data, opts);
    spec.labels.slice(1).forEach(function (label, k) {
      var l = document.createElement('label');
      var cb = document.createElement('input');
      cb.type = 'checkbox'; cb.checked = true; cb.setAttribute('data-series', String(k));
      cb.addEventListener('change', function () { g.setVisibility(k, cb.checked); });
      l.appendChild(cb); l.appendChild(document.createTextNode(' ' + label));
      toggles.appendChild(l);
    });
    if (notes.length) {
      var s = document.createElement('span'); s.textContent = '— ' + notes.join(', ');
      toggles.appendChild(s);
    }
    fig.setAttribute('data-interactive', 'yes');
    return g;
  }

  function interactive() {
    if (typeof Dygraph === 'undefined') return 0;
    var blocks = document.querySelectorAll('figure.plot > script.plot-data');
    var made = 0;
    for (var i = 0; i < blocks.length; i++) {
      try {
        build(blocks[i].parentNode, JSON.parse(blocks[i].textContent), i + 1);
        made++;
      } catch (e) {
        blocks[i].parentNode.setAttribute('data-interactive-error', String(e));
      }
    }
    if (made) document.body.classList.add('interactive');
    return made;
  }

  function rendered(fig) {
    var canvases = fig.querySelectorAll('.dyg canvas');
    for (var c = 0; c < canvases.length; c++) if (canvases[c].width > 0 && canvases[c].height > 0) return true;
    var paths = fig.querySelectorAll('path.trace');
    for (var k = 0; k < paths.length; k++) {
      var p = paths[k];
      var len = p.getTotalLength ? p.getTotalLength() : 0;
      var bb = p.getBBox ? p.getBBox() : { width: 0, height: 0 };
      if (len > 0 && (bb.width > 0 || bb.height > 0)) return true;
    }
    return false;
  }

  function check() {
    var made = interactive();
    var figs = document.querySelectorAll('figure.plot');
    var ok = 0;
    for (var i = 0; i < figs.length; i++) {
      if (rendered(figs[i])) { ok++; figs[i].setAttribute('data-rendered', 'yes'); }
    }
    document.body.setAttribute('data-plots-total', String(figs.length));
    document.body.setAttribute('data-plots-rendered', String(ok));
    document.body.setAttribute('data-plots-interactive', String(made));
  }
  if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', check); else check();
})();

// finhil report — runs offline. Counts plots that actually rendered (a trace path with a length and a
// non-empty bounding box) and records the numbers on <body>, so a headless browser's --dump-dom shows them.
(function () {
  function check() {
    var figs = document.querySelectorAll('figure.plot');
    var ok = 0;
    for (var i = 0; i < figs.length; i++) {
      var paths = figs[i].querySelectorAll('path.trace');
      for (var k = 0; k < paths.length; k++) {
        var p = paths[k];
        var len = p.getTotalLength ? p.getTotalLength() : 0;
        var bb = p.getBBox ? p.getBBox() : { width: 0, height: 0 };
        if (len > 0 && (bb.width > 0 || bb.height > 0)) { ok++; figs[i].setAttribute('data-rendered', 'yes'); break; }
      }
    }
    document.body.setAttribute('data-plots-total', String(figs.length));
    document.body.setAttribute('data-plots-rendered', String(ok));
  }
  if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', check); else check();
})();

// MathJax 3 for the equations of docs/model.md: pymdownx.arithmatex (generic mode, mkdocs.yml) writes each
// formula as \( ... \) or \[ ... \] inside an element of class "arithmatex"; only those are typeset. The
// page is re-typeset on every instant navigation (mkdocs-material's document$ observable).
window.MathJax = {
  tex: {
    inlineMath: [["\\(", "\\)"]],
    displayMath: [["\\[", "\\]"]],
    processEscapes: true,
    processEnvironments: true,
  },
  options: {
    ignoreHtmlClass: ".*|",
    processHtmlClass: "arithmatex",
  },
};

document$.subscribe(() => {
  MathJax.startup.output.clearCache();
  MathJax.typesetClear();
  MathJax.texReset();
  MathJax.typesetPromise();
});

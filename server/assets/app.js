// The dashboard's pages: the queue, one study (live while it runs) and a
// comparison of studies. The server sends data only (JSON columns and
// Server-Sent Events); the scripts before this one (common.js, chart.js,
// queue.js, summary.js, precise.js, study.js, compare.js) build every
// element with the DOM API and draw the charts with uPlot. Metric and
// series names, and each metric's axis label, come from the data: nothing
// here knows which metrics a mechanism reports.
"use strict";

async function main() {
  const box = document.getElementById("main");
  try {
    const me = await showMe();
    const path = location.pathname;
    const study = path.match(/^\/studies\/(\d+)$/);
    if (study) await studyPage(box, study[1]);
    else if (path === "/compare") await comparePage(box);
    else await queuePage(box, me);
  } catch (e) {
    say(e.message);
  }
}

main();

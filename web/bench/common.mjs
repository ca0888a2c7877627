// What the page benchmarks share: the page's own signals that a run is done, and a seed
// step as the slider gives it.

/** The number of runs the page has drawn. */
export const done = (page) => page.evaluate(() => Number(document.body.dataset.done));

/** Wait until no run is running or waiting and more than `after` runs are drawn. */
export const settle = (page, after) => page.waitForFunction((k) => document.body.dataset.busy === 'false' && Number(document.body.dataset.done) > k, after, { timeout: 120000 });

/** Set the seed slider to `seed` as an input event of the slider does. */
export const setSeed = (page, seed) => page.$eval('#seed', (el, v) => { el.value = String(v); el.dispatchEvent(new Event('input', { bubbles: true })); }, seed);

import { App } from './app.js';

const app = new App();
window.facet = app;  // for the console and the browser tests
app.start().catch((e) => {
  console.error(e);
  document.body.dataset.ready = 'error';
});

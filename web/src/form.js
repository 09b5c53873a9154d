// A job form generated from a job type's JSON Schema (GET /v1/job-types): one labelled control
// per parameter, nested objects as fieldsets, free-form values (scenes, point lists) as JSON
// text. Errors from problem+json land next to the field their pointer names.

let uid = 0;
const CAMERA_FIELDS = new Set(['camera', 'viewport', 'eye']);

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === 'class') e.className = v;
    else if (k === 'text') e.textContent = v;
    else e.setAttribute(k, v === true ? '' : String(v));
  }
  for (const c of children) if (c) e.append(c);
  return e;
}

function isVector(s) {
  return s.type === 'array' && s.items && (s.items.type === 'number' || s.items.type === 'integer') &&
    s.minItems === s.maxItems && s.minItems >= 2 && s.minItems <= 4;
}

function humanName(name) { return name.replace(/_/g, ' '); }

function rangeText(s) {
  const lo = s.minimum ?? s.exclusiveMinimum;
  const hi = s.maximum ?? s.exclusiveMaximum;
  const parts = [];
  if (lo !== undefined && lo > -1e29) parts.push(`${s.exclusiveMinimum !== undefined ? '>' : '≥'} ${lo}`);
  if (hi !== undefined && hi < 1e29) parts.push(`${s.exclusiveMaximum !== undefined ? '<' : '≤'} ${hi}`);
  return parts.join(', ');
}

/** A form for `schema` (an object schema) whose values live under JSON pointer `base`. */
export class JobForm {
  constructor(container, schema, { base = '/params' } = {}) {
    this.container = container;
    this.schema = schema;
    this.fields = [];   // {pointer, path, schema, get(), set(v), errorEl, wrapper, focus()}
    this.root = el('div', { class: 'job-form' });
    this.cameraFields = [];
    this.buildObject(this.root, schema, [], base);
    container.replaceChildren(this.root);
  }

  buildObject(parent, schema, path, base) {
    const props = schema.properties || {};
    for (const [name, sub] of Object.entries(props)) {
      const p = [...path, name];
      const pointer = `${base}/${p.join('/')}`;
      if (sub.type === 'object' && sub.properties && Object.keys(sub.properties).length) {
        const fs = el('fieldset', { class: 'group', 'data-pointer': pointer });
        fs.append(el('legend', { text: humanName(name) }));
        if (sub.description) fs.append(el('p', { class: 'desc', text: sub.description }));
        const err = el('p', { class: 'field-error', role: 'alert', hidden: true });
        fs.append(err);
        this.fields.push({ pointer, path: p, schema: sub, group: true, errorEl: err, wrapper: fs, focus: () => fs.querySelector('input,select,textarea')?.focus() });
        this.buildObject(fs, sub, p, base);
        parent.append(fs);
        if (CAMERA_FIELDS.has(name)) this.cameraFields.push(name);
      } else {
        parent.append(this.buildField(name, sub, p, pointer));
        if (CAMERA_FIELDS.has(name) && path.length === 0) this.cameraFields.push(name);
      }
    }
  }

  buildField(name, s, path, pointer) {
    const id = `f${++uid}-${path.join('-')}`;
    const wrap = el('div', { class: 'field', 'data-pointer': pointer, 'data-name': path.join('.') });
    const label = el('label', { for: id, text: humanName(name) });
    const descId = `${id}-desc`;
    const errId = `${id}-err`;
    const hint = [s.description, rangeText(s)].filter(Boolean).join(' ');
    const desc = hint ? el('p', { class: 'desc', id: descId, text: hint }) : null;
    const err = el('p', { class: 'field-error', id: errId, role: 'alert', hidden: true });
    const described = [desc ? descId : null, errId].filter(Boolean).join(' ');
    const def = s.default;
    let control, get, set;

    if (Array.isArray(s.enum)) {
      control = el('select', { id, name: pointer, 'aria-describedby': described });
      // Without a default the choice may stay unmade (e.g. a levelset's optional slice).
      if (def === undefined) control.append(el('option', { value: '', text: 'not set' }));
      for (const v of s.enum) control.append(el('option', { value: String(v), text: String(v) }));
      get = () => (control.value === '' ? undefined : control.value);
      set = (v) => { control.value = v === undefined || v === null ? '' : String(v); };
    } else if (s.type === 'boolean') {
      control = el('input', { id, type: 'checkbox', name: pointer, 'aria-describedby': described });
      get = () => control.checked;
      set = (v) => { control.checked = !!v; };
      wrap.classList.add('check');
    } else if (s.type === 'integer' || s.type === 'number') {
      control = el('input', {
        id, type: 'number', name: pointer, inputmode: s.type === 'integer' ? 'numeric' : 'decimal',
        step: s.type === 'integer' ? '1' : 'any', 'aria-describedby': described,
        placeholder: def === undefined ? 'not set' : undefined,
      });
      get = () => (control.value.trim() === '' ? undefined : Number(control.value));
      set = (v) => { control.value = v === undefined || v === null ? '' : String(v); };
    } else if (isVector(s)) {
      control = el('div', { class: 'vector', role: 'group', 'aria-labelledby': `${id}-label`, 'aria-describedby': described });
      label.id = `${id}-label`;
      label.removeAttribute('for');
      const axes = s.minItems === 2 ? ['w', 'h'] : ['x', 'y', 'z', 'w'];
      const inputs = [];
      for (let i = 0; i < s.minItems; i++) {
        const inp = el('input', { id: i === 0 ? id : `${id}-${i}`, type: 'number', step: 'any', 'aria-label': `${humanName(name)} ${axes[i]}`, name: `${pointer}/${i}` });
        inputs.push(inp);
        control.append(inp);
      }
      get = () => (inputs.every((i) => i.value.trim() === '') ? undefined : inputs.map((i) => Number(i.value)));
      set = (v) => inputs.forEach((inp, i) => { inp.value = Array.isArray(v) && v[i] !== undefined ? String(v[i]) : ''; });
    } else {
      // Free-form JSON: scenes, point lists, anything without a simple control.
      control = el('textarea', { id, name: pointer, rows: s.type === 'object' ? 10 : 4, spellcheck: 'false', class: 'json', 'aria-describedby': described });
      get = () => {
        const t = control.value.trim();
        if (t === '') return undefined;
        try { return JSON.parse(t); } catch (e) { throw Object.assign(new Error(`not valid JSON: ${e.message}`), { pointer }); }
      };
      set = (v) => { control.value = v === undefined ? '' : JSON.stringify(v, null, 1).replace(/\n\s+(?=[\d\-\]])/g, ' '); };
    }
    if (def !== undefined) set(def);
    wrap.append(label, control);
    if (desc) wrap.append(desc);
    wrap.append(err);
    this.fields.push({ pointer, path, schema: s, get, set, errorEl: err, wrapper: wrap, control, focus: () => (control.matches('div') ? control.querySelector('input') : control).focus() });
    return wrap;
  }

  /** The params object; throws an error with .pointer when a JSON field does not parse. */
  values() {
    const out = {};
    for (const f of this.fields) {
      if (f.group) continue;
      const v = f.get();
      if (v === undefined) continue;
      let o = out;
      for (const k of f.path.slice(0, -1)) o = o[k] ??= {};
      o[f.path[f.path.length - 1]] = v;
    }
    return out;
  }

  /** Sets the fields named in `params` (a preset, a job's params); others go back to defaults. */
  setValues(params, { reset = true } = {}) {
    for (const f of this.fields) {
      if (f.group) continue;
      let v = params;
      for (const k of f.path) v = v && typeof v === 'object' ? v[k] : undefined;
      if (v !== undefined) f.set(v);
      else if (reset) f.set(f.schema.default);
    }
  }

  clearErrors() {
    for (const f of this.fields) {
      f.errorEl.hidden = true;
      f.errorEl.textContent = '';
      f.wrapper.classList.remove('invalid');
      f.control?.removeAttribute('aria-invalid');
    }
  }

  /**
   * Shows [{pointer, message}] next to their fields: the field with the longest pointer that
   * is a prefix of the error's (a scene error deep in the tree lands on the scene field, with
   * the rest of the pointer). Returns the errors no field took.
   */
  setErrors(errors) {
    this.clearErrors();
    const rest = [];
    let first = null;
    for (const e of errors) {
      const ptr = e.pointer || '';
      let best = null;
      for (const f of this.fields)
        if ((ptr === f.pointer || ptr.startsWith(`${f.pointer}/`)) && (!best || f.pointer.length > best.pointer.length)) best = f;
      if (!best) { rest.push(e); continue; }
      const where = ptr.length > best.pointer.length ? `${ptr.slice(best.pointer.length + 1)}: ` : '';
      best.errorEl.hidden = false;
      best.errorEl.textContent = (best.errorEl.textContent ? `${best.errorEl.textContent}; ` : '') + where + e.message;
      best.wrapper.classList.add('invalid');
      best.control?.setAttribute('aria-invalid', 'true');
      first ??= best;
    }
    first?.focus();
    return rest;
  }
}

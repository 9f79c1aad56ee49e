// report.json against web/ui/report.schema.json, the same JSON Schema subset as the server's
// checker (web/json_schema.h): type, enum, minimum, properties, required, additionalProperties,
// items, minItems, maxItems and $ref to "#/$defs/NAME". An unsupported keyword is an error, not
// ignored.

const KNOWN = new Set(['$schema', '$id', '$defs', 'title', 'description', 'type', 'enum', 'minimum',
                       '$ref', 'properties', 'additionalProperties', 'required', 'items', 'minItems',
                       'maxItems']);

function hasType(v, type) {
  switch (type) {
    case 'object': return v !== null && typeof v === 'object' && !Array.isArray(v);
    case 'array': return Array.isArray(v);
    case 'string': return typeof v === 'string';
    case 'boolean': return typeof v === 'boolean';
    case 'null': return v === null;
    case 'integer': return Number.isInteger(v);
    case 'number': return typeof v === 'number';
    default: return false;
  }
}

function resolve(root, ref) {
  if (ref === '#') return root;
  const prefix = '#/$defs/';
  return ref.startsWith(prefix) ? (root.$defs || {})[ref.slice(prefix.length)] : undefined;
}

// Returns the problems ("<where>: <what>") of `value` against the schema at `ref` of `root`.
export function checkAgainstSchema(root, value, ref = '#') {
  const errors = [];
  const fail = (where, what) => errors.push(`${where || '/'}: ${what}`);
  const check = (schema, v, where) => {
    for (const key of Object.keys(schema)) {
      if (!KNOWN.has(key)) fail(where, `the schema uses '${key}', which this checker does not support`);
    }
    if (schema.$ref !== undefined) {
      const target = resolve(root, schema.$ref);
      if (!target) return fail(where, `the schema refers to ${schema.$ref}, which does not exist`);
      check(target, v, where);
    }
    if (schema.type !== undefined) {
      const types = Array.isArray(schema.type) ? schema.type : [schema.type];
      if (!types.some(t => hasType(v, t))) {
        return fail(where, `expected ${JSON.stringify(schema.type)}, found ${v === null ? 'null' : Array.isArray(v) ? 'array' : typeof v}`);
      }
    }
    if (schema.enum !== undefined && !schema.enum.some(e => JSON.stringify(e) === JSON.stringify(v))) {
      fail(where, `${JSON.stringify(v)} is not one of ${JSON.stringify(schema.enum)}`);
    }
    if (schema.minimum !== undefined && typeof v === 'number' && v < schema.minimum) {
      fail(where, `${v} is below the minimum ${schema.minimum}`);
    }
    if (Array.isArray(v) && schema.minItems !== undefined && v.length < schema.minItems) {
      fail(where, `${v.length} items, fewer than the minimum ${schema.minItems}`);
    }
    if (Array.isArray(v) && schema.maxItems !== undefined && v.length > schema.maxItems) {
      fail(where, `${v.length} items, more than the maximum ${schema.maxItems}`);
    }
    if (hasType(v, 'object')) {
      const properties = schema.properties || {};
      for (const [key, sub] of Object.entries(v)) {
        if (Object.hasOwn(properties, key)) check(properties[key], sub, `${where}/${key}`);
        else if (schema.additionalProperties === false) fail(where, `unknown key '${key}'`);
        else if (hasType(schema.additionalProperties, 'object')) check(schema.additionalProperties, sub, `${where}/${key}`);
      }
      for (const key of schema.required || []) {
        if (!Object.hasOwn(v, key)) fail(where, `missing key '${key}'`);
      }
    }
    if (Array.isArray(v) && schema.items !== undefined) {
      v.forEach((item, i) => check(schema.items, item, `${where}/${i}`));
    }
  };
  const start = resolve(root, ref);
  if (!start) return [`/: the schema has no ${ref}`];
  check(start, value, '');
  return errors;
}

// The server's REST API (docs/web-api.md). Every call answers JSON, or
// throws an Error with the server's JSON error message and its status.

const TOKEN_KEY = 'cairn.operator-token';
const OPERATOR_KEY = 'cairn.operator-name';

/** The operator token, kept for this tab only (sessionStorage). */
export function operatorToken() {
  return sessionStorage.getItem(TOKEN_KEY) ?? '';
}
export function setOperatorToken(token, name) {
  sessionStorage.setItem(TOKEN_KEY, token);
  sessionStorage.setItem(OPERATOR_KEY, name);
}
export function operatorName() {
  return sessionStorage.getItem(OPERATOR_KEY) ?? 'operator';
}

export class ApiError extends Error {
  constructor(status, message) {
    super(message);
    this.status = status;
  }
}

export async function call(method, path, body, { operator = false } = {}) {
  const headers = {};
  if (body !== undefined) headers['Content-Type'] = 'application/json';
  if (operator && operatorToken()) headers.Authorization = `Bearer ${operatorToken()}`;
  const response = await fetch(path, {
    method,
    headers,
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const text = await response.text();
  let data = null;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    data = { error: text };
  }
  if (!response.ok) throw new ApiError(response.status, data?.error ?? `HTTP ${response.status}`);
  return data;
}

/** Opens the WebSocket and calls onMessage(message) for each typed message. */
export function subscribe(onMessage, onStatus) {
  let socket = null;
  const open = () => {
    const scheme = location.protocol === 'https:' ? 'wss' : 'ws';
    socket = new WebSocket(`${scheme}://${location.host}/ws`);
    socket.onopen = () => onStatus(true);
    socket.onmessage = (event) => onMessage(JSON.parse(event.data));
    socket.onclose = () => {
      onStatus(false);
      setTimeout(open, 1000);  // the server restarted or the network dropped: the state comes again
    };
  };
  open();
}

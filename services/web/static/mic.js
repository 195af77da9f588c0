// Hold to talk: the microphone through an AudioWorklet, recorded as 16 kHz mono 16-bit WAV (the
// rate the robot's recognizer hears at), at most MAX_SECONDS long.
export const RATE = 16000;
export const MAX_SECONDS = 30;

// The browser's own processing off: with echo cancellation, noise suppression and automatic
// gain on, the recognizer heard nothing of a recording.
const CONSTRAINTS = { audio: { echoCancellation: false, noiseSuppression: false,
                               autoGainControl: false, channelCount: 1 } };

function resampled(samples, from) {
  if (from === RATE) return samples;
  const out = new Float32Array(Math.floor(samples.length * RATE / from));
  const step = from / RATE;
  for (let i = 0; i < out.length; i++) {
    const x = i * step, j = Math.floor(x), t = x - j;
    out[i] = samples[j] * (1 - t) + (samples[j + 1] ?? samples[j]) * t;
  }
  return out;
}

export function wav(samples) {
  const data = new DataView(new ArrayBuffer(44 + samples.length * 2));
  const text = (at, s) => { for (let i = 0; i < s.length; i++) data.setUint8(at + i, s.charCodeAt(i)); };
  text(0, "RIFF"); data.setUint32(4, 36 + samples.length * 2, true); text(8, "WAVE");
  text(12, "fmt "); data.setUint32(16, 16, true); data.setUint16(20, 1, true);
  data.setUint16(22, 1, true); data.setUint32(24, RATE, true); data.setUint32(28, RATE * 2, true);
  data.setUint16(32, 2, true); data.setUint16(34, 16, true);
  text(36, "data"); data.setUint32(40, samples.length * 2, true);
  for (let i = 0; i < samples.length; i++) {
    const s = Math.max(-1, Math.min(1, samples[i]));
    data.setInt16(44 + i * 2, s < 0 ? s * 0x8000 : s * 0x7fff, true);
  }
  return data.buffer;
}

// Start recording; resolves to { stop }: stop() resolves to the WAV (an ArrayBuffer). It stops
// by itself after MAX_SECONDS (onLimit is called then).
export async function record(onLimit) {
  const stream = await navigator.mediaDevices.getUserMedia(CONSTRAINTS);
  let context;
  try {
    context = new AudioContext({ sampleRate: RATE });
  } catch {
    context = new AudioContext();  // a browser that cannot resample the microphone itself
  }
  await context.audioWorklet.addModule("/static/capture.js");
  const source = context.createMediaStreamSource(stream);
  const capture = new AudioWorkletNode(context, "capture");
  const chunks = [];
  let length = 0;
  const limit = MAX_SECONDS * context.sampleRate;
  let timer;
  const stop = async () => {
    clearTimeout(timer);
    capture.port.onmessage = null;
    source.disconnect();
    capture.disconnect();
    silent.disconnect();
    for (const track of stream.getTracks()) track.stop();
    await context.close();
    const all = new Float32Array(length);
    let at = 0;
    for (const chunk of chunks) { all.set(chunk, at); at += chunk.length; }
    return wav(resampled(all, context.sampleRate));
  };
  capture.port.onmessage = (e) => {
    if (length + e.data.length > limit) return;
    chunks.push(e.data);
    length += e.data.length;
  };
  const silent = context.createGain();  // pulled by the output, so that it runs
  silent.gain.value = 0;
  source.connect(capture);
  capture.connect(silent).connect(context.destination);
  timer = setTimeout(() => onLimit?.(), MAX_SECONDS * 1000 - 100);
  return { stop };
}

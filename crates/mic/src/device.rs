//! Recording from a sound input device (default cargo feature `microphone`: cpal, which on Linux
//! links ALSA; `scripts/setup/microphone.sh` installs `libasound2-dev`). The stream takes the
//! device's default configuration (rate, channels, sample format, logged as "microphone opened")
//! and is mixed down to mono; the Audio Recorder resamples.

use std::time::Duration;

use cpal::traits::{DeviceTrait, HostTrait, StreamTrait};
use speech::audio::Audio;
use tokio::sync::mpsc;

/// A device that delivers nothing for this long has stopped (unplugged, or its driver stalled):
/// the recording fails, instead of the robot waiting for ever for its turn. Devices deliver a
/// block every few tens of milliseconds.
pub const MAX_DEVICE_SILENCE: Duration = Duration::from_secs(5);

/// What the device's stream delivers: mono samples, or the error it reported.
pub type Delivery = Result<Vec<f32>, String>;

/// The next block of a recording: `Ok(None)` when the stream ended, an error when it failed
/// or fell silent for [`MAX_DEVICE_SILENCE`].
pub async fn next_block(
    rx: &mut mpsc::UnboundedReceiver<Delivery>,
) -> Result<Option<Vec<f32>>, String> {
    match tokio::time::timeout(MAX_DEVICE_SILENCE, rx.recv()).await {
        Ok(Some(Ok(block))) => Ok(Some(block)),
        Ok(Some(Err(e))) => Err(format!("the microphone stream failed: {e}")),
        Ok(None) => Ok(None),
        Err(_) => Err(format!(
            "the microphone delivered no audio for {} s (unplugged or stalled)",
            MAX_DEVICE_SILENCE.as_secs()
        )),
    }
}

/// An input device: the default one, or the first whose name contains `name`. The cpal stream
/// lives on its own thread (it is not `Send` on every host), which forwards mono samples over
/// a channel while a recording is on.
#[derive(Default)]
pub struct Device {
    name: Option<String>,
    stop: Option<std::sync::mpsc::Sender<()>>,
}

/// The input devices of the default host, one line each: the device id (ALSA's PCM name, what
/// `--device` matches first) and its description.
pub fn input_device_names() -> Result<Vec<String>, String> {
    let devices = cpal::default_host()
        .input_devices()
        .map_err(|e| e.to_string())?;
    Ok(devices
        .map(|d| {
            let (id, description) = device_labels(&d);
            if description.is_empty() || description == id {
                id
            } else {
                format!("{id}\t{description}")
            }
        })
        .collect())
}

/// The device's id without the host (`cairwav`, `hw:CARD=Device,DEV=0`) and its description.
fn device_labels(device: &cpal::Device) -> (String, String) {
    let id = device.id().map(|id| id.id().to_owned()).unwrap_or_default();
    let description = device
        .description()
        .map(|d| d.name().to_owned())
        .unwrap_or_default();
    (id, description)
}

fn open_device(name: Option<&str>) -> Result<cpal::Device, String> {
    let host = cpal::default_host();
    let Some(wanted) = name else {
        return host
            .default_input_device()
            .ok_or_else(|| "no sound input device".to_owned());
    };
    let mut devices: Vec<cpal::Device> = host.input_devices().map_err(|e| e.to_string())?.collect();
    // The exact id first, then an id or description that contains the name.
    let labels: Vec<(String, String)> = devices.iter().map(device_labels).collect();
    let at = labels
        .iter()
        .position(|(id, _)| id == wanted)
        .or_else(|| {
            labels
                .iter()
                .position(|(id, d)| id.contains(wanted) || d.contains(wanted))
        })
        .ok_or_else(|| {
            format!("no sound input device named like {wanted:?} (see --list-devices)")
        })?;
    Ok(devices.swap_remove(at))
}

fn mono<T: Copy>(data: &[T], channels: usize, to_f32: impl Fn(T) -> f32) -> Vec<f32> {
    data.chunks(channels.max(1))
        .map(|frame| frame.iter().map(|&s| to_f32(s)).sum::<f32>() / frame.len() as f32)
        .collect()
}

impl Device {
    /// The device named like `name` (`None`: the default input).
    pub fn new(name: Option<String>) -> Self {
        Self { name, stop: None }
    }

    /// Starts recording: the rate and a channel of mono sample blocks.
    pub async fn start(&mut self) -> Result<(u32, mpsc::UnboundedReceiver<Delivery>), String> {
        self.stop();
        let (tx, rx) = mpsc::unbounded_channel();
        let (ready_tx, ready_rx) = tokio::sync::oneshot::channel::<Result<u32, String>>();
        let (stop_tx, stop_rx) = std::sync::mpsc::channel::<()>();
        let name = self.name.clone();
        std::thread::spawn(move || {
            let opened = (|| {
                let device = open_device(name.as_deref())?;
                let supported = device.default_input_config().map_err(|e| e.to_string())?;
                let channels = usize::from(supported.channels());
                let rate = supported.sample_rate();
                let config = supported.config();
                tracing::info!(
                    rate,
                    channels,
                    format = ?supported.sample_format(),
                    "microphone opened"
                );
                // Passed on: a device that fails (unplugged) may deliver nothing more.
                let errors = tx.clone();
                let on_error = move |e: cpal::Error| {
                    tracing::warn!(error = %e, "microphone stream error");
                    let _ = errors.send(Err(e.to_string()));
                };
                let stream = match supported.sample_format() {
                    cpal::SampleFormat::F32 => device.build_input_stream::<f32, _, _>(
                        config,
                        move |data: &[f32], _: &cpal::InputCallbackInfo| {
                            let _ = tx.send(Ok(mono(data, channels, |s| s)));
                        },
                        on_error,
                        None,
                    ),
                    cpal::SampleFormat::I16 => device.build_input_stream::<i16, _, _>(
                        config,
                        move |data: &[i16], _: &cpal::InputCallbackInfo| {
                            let _ = tx.send(Ok(mono(data, channels, |s| f32::from(s) / 32768.0)));
                        },
                        on_error,
                        None,
                    ),
                    other => return Err(format!("unsupported sample format {other:?}")),
                }
                .map_err(|e| e.to_string())?;
                stream.play().map_err(|e| e.to_string())?;
                Ok((stream, rate))
            })();
            match opened {
                Ok((stream, rate)) => {
                    let _ = ready_tx.send(Ok(rate));
                    // Until stop() drops the sender.
                    let _ = stop_rx.recv();
                    drop(stream);
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                }
            }
        });
        // Awaited, not blocked on: a device whose open hangs must not hold a runtime thread.
        let rate = tokio::time::timeout(MAX_DEVICE_SILENCE, ready_rx)
            .await
            .map_err(|_| {
                format!(
                    "the microphone did not open within {} s",
                    MAX_DEVICE_SILENCE.as_secs()
                )
            })?
            .map_err(|_| "the microphone thread ended".to_owned())??;
        self.stop = Some(stop_tx);
        Ok((rate, rx))
    }

    /// Stops recording.
    pub fn stop(&mut self) {
        self.stop = None;
    }

    /// Records `seconds` of audio.
    pub async fn record(&mut self, seconds: f64) -> Result<Audio, String> {
        let (rate, mut rx) = self.start().await?;
        let want = (seconds * f64::from(rate)) as usize;
        let mut samples = Vec::with_capacity(want);
        while samples.len() < want {
            match next_block(&mut rx).await {
                Ok(Some(block)) => samples.extend(block),
                Ok(None) => break,
                Err(e) => {
                    self.stop();
                    return Err(e);
                }
            }
        }
        self.stop();
        samples.truncate(want);
        Ok(Audio::new(samples, rate))
    }
}

// samples/web/ibvr-web.d.ts: the types of the embeddable web viewer (ibvr-web.mjs).

/** A camera: eye and point looked at in world units, up direction, full vertical field of view in degrees. */
export interface IbvrCamera {
  eye: [number, number, number];
  at: [number, number, number];
  up: [number, number, number];
  fov: number;
}

export interface IbvrStats {
  /** Distinct key views the last draw's vertices selected. */
  viewsWanted: number;
  /** Of those, whose bytes were not fetched yet (drawn from a resident neighbour meanwhile). */
  viewsPending: number;
  /** Of those, not resident in time (pending, or over the texture budget). */
  viewsMissing: number;
  residentViews: number;
  /** Key views decoded and uploaded by the last draw. */
  uploads: number;
  /** Key views left out since opening (damaged: they failed their checksums or decoding). */
  failedViews: number;
  /** GPU memory of the key-view slots. */
  textureBytes: number;
  viewCount: number;
  viewsFetched: number;
  fetchedBytes: number;
  totalBytes: number;
  /** False when the server ignored range requests (the whole file came at once) or for an ArrayBuffer. */
  ranges: boolean;
}

export interface IbvrOpenOptions {
  /** Name used in messages for an ArrayBuffer source (default "asset.olf"). */
  name?: string;
  /** Called when fetched bytes arrive: draw again to use them. */
  onupdate?: () => void;
  /** Passed to the Emscripten module factory (e.g. locateFile to serve ibvr.wasm from elsewhere). */
  moduleOptions?: Record<string, unknown>;
  /**
   * Key views blended per vertex, 1..4 (default 4, the runtime's: the four key views around an eye
   * between them, blended evenly). 3 is about a fifth less work per frame at lower quality
   * (docs/benchmarks.md, "Four views per vertex as the default"). open() rejects any other value.
   */
  viewsPerVertex?: number;
}

/** One asset drawn into one canvas (its own WebAssembly instance and WebGL2 context; the canvas need not be in the document). */
export class IbvrViewer {
  /**
   * Opens an .olf asset from a URL (read with HTTP range requests: only the bytes frames use) or
   * from an ArrayBuffer holding the whole file. Rejects with an Error naming the asset and the
   * problem (not an asset, truncated, damaged small sections, HTTP errors, no WebGL2).
   */
  static open(canvas: HTMLCanvasElement, source: string | URL | ArrayBuffer, options?: IbvrOpenOptions): Promise<IbvrViewer>;
  readonly canvas: HTMLCanvasElement;
  /** The camera draw() uses; starts at key camera 0. Width and height are the canvas's. */
  camera: IbvrCamera;
  onupdate: (() => void) | null;
  readonly totalBytes: number;
  readonly fetchedBytes: number;
  readonly viewCount: number;
  /** The runtime's warnings (key views left out), one per line. */
  readonly warnings: string;
  /** The last failed fetch, if any. */
  readonly fetchError: string;
  /** Key views blended per vertex (the open option). */
  readonly viewsPerVertex: number;
  /** Key camera `index`, or null. */
  keyCamera(index: number): IbvrCamera | null;
  setCamera(camera: Partial<IbvrCamera>): void;
  /**
   * The key-view lookups of the next draws: 'linear' (bilinear, the default) or 'cubic'
   * (Catmull-Rom bicubic: sharper between key-view texels, more work per pixel). Throws on any
   * other value.
   */
  setFilter(filter: 'linear' | 'cubic'): void;
  /**
   * Draws at the camera over `background` (RGB in 0..1, default black) into the whole canvas and
   * fetches the key views it blends that are not here yet. True when the frame used every view it
   * wanted (the image an unlimited budget gives).
   */
  draw(background?: [number, number, number]): boolean;
  stats(): IbvrStats;
  /** The proxy's box in world units. */
  bounds(): { min: [number, number, number]; max: [number, number, number] };
  /** Frees the renderer, the asset and the module's memory; the canvas keeps its last image. */
  dispose(): void;
}

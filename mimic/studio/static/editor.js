// mimic studio: the deck editor. A textarea over a coloured <pre> (the same font and
// padding), a gutter of line numbers with a dot per diagnostic, the card fields of a
// card-form deck, and marks at the diagnostics' line and column; hovering a mark or a dot
// shows the message and its did-you-mean. Plain JavaScript, no library.
"use strict";

const MimicEditor = (() => {
  const TOKEN = /(\d+\.?\d*(?:[ED][+-]?\d+)?(?![A-Za-z0-9_])|\.\d+(?:[ED][+-]?\d+)?(?![A-Za-z0-9_]))|([A-Za-z0-9_$]+)|(\.[A-Za-z]+\.)|(\s+)|(.)/gi;
  const CARD_STOPS = [10, 19, 28, 37, 46, 55, 64];

  function escapeHtml(s) {
    return s.replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));
  }

  // One class per character of a line: cm comment, tt title, kw keyword, fn function,
  // tg result name, lcv logical-control field, id name, nm number, op operator, dt data card.
  function classify(line, ctx) {
    const cls = new Array(line.length).fill("");
    const fill = (a, b, c) => { for (let i = a; i < b; i++) cls[i] = c; };
    const up = line.trim().toUpperCase();
    if (line.startsWith("*")) { fill(0, line.length, "cm"); return cls; }
    if (ctx.dialect === "mimic" && line.startsWith("/")) { fill(0, line.length, "tt"); return cls; }
    if (up === "<EOR>" || up === "<EOF>") { fill(0, line.length, "kw"); ctx.data = true; return cls; }
    if (ctx.dialect === "csmp" && /^\s*(TITLE|LABEL)\b/i.test(line)) {
      const m = /^\s*(TITLE|LABEL)\b/i.exec(line);
      fill(0, m[0].length, "kw"); fill(m[0].length, line.length, "tt"); return cls;
    }
    if (ctx.data) {
      for (const m of line.matchAll(TOKEN)) if (m[1]) fill(m.index, m.index + m[0].length, "dt");
      return cls;
    }
    let start = 0;
    if (ctx.cardForm && /^[A-Za-z0-9_]+\s*$/.test(line.slice(0, 8)) && line[8] === " ") {
      fill(0, 8, "lcv"); start = 8;
    }
    const tokens = [...line.slice(start).matchAll(TOKEN)].map((m) => ({ m, at: m.index + start }));
    let first = true;
    tokens.forEach(({ m, at }, k) => {
      const end = at + m[0].length;
      if (m[4]) return;
      if (m[1]) { fill(at, end, "nm"); first = false; return; }
      if (m[3] || m[5]) { fill(at, end, "op"); first = false; return; }
      const word = m[2].toUpperCase();
      let next = tokens[k + 1];
      if (next && next.m[4]) next = tokens[k + 2];
      const call = next && next.m[0] === "(";
      const words = ctx.words[ctx.dialect] || { functions: [], keywords: [] };
      if (words.keywords.includes(word) && (first || call)) fill(at, end, "kw");
      else if (call && words.functions.includes(word)) fill(at, end, "fn");
      else if (first && (ctx.cardForm && at >= 9 && at <= 10 || next && next.m[0] === "=")) fill(at, end, "tg");
      else fill(at, end, "id");
      if (word === "END" && first && ctx.dialect === "mimic" && tokens.filter((t) => !t.m[4]).length === 1) ctx.data = true;
      first = false;
    });
    return cls;
  }

  class Editor {
    constructor(root, { onChange, words }) {
      this.root = root;
      this.onChange = onChange;
      this.words = words || {};
      this.dialect = "mimic";
      this.cardForm = false;
      this.diagnostics = [];
      this.text = root.querySelector("textarea");
      this.hl = root.querySelector(".hl");
      this.gutter = root.querySelector(".gutter");
      this.fields = root.querySelector(".fields");
      this.ruler = root.querySelector(".ruler");
      this.tip = root.querySelector(".tip");
      this.measure();
      this.text.addEventListener("input", () => { this.render(); this.onChange && this.onChange(this.value); });
      this.text.addEventListener("scroll", () => this.sync());
      this.text.addEventListener("keydown", (e) => this.key(e));
      this.text.addEventListener("mousemove", (e) => this.hover(e));
      this.text.addEventListener("mouseleave", () => this.hideTip());
      this.gutter.addEventListener("mousemove", (e) => this.hoverGutter(e));
      this.gutter.addEventListener("mouseleave", () => this.hideTip());
      window.addEventListener("resize", () => this.sync());
    }

    measure() {
      const probe = document.createElement("span");
      probe.className = "probe";
      probe.textContent = "M".repeat(100);
      this.hl.appendChild(probe);
      this.charWidth = probe.getBoundingClientRect().width / 100 || 8;
      probe.remove();
      const style = getComputedStyle(this.text);
      this.lineHeight = parseFloat(style.lineHeight) || 18;
      this.padTop = parseFloat(style.paddingTop) || 0;
      this.padLeft = parseFloat(style.paddingLeft) || 0;
    }

    get value() { return this.text.value; }

    set value(v) {
      this.text.value = v;
      this.text.scrollTop = 0;
      this.text.scrollLeft = 0;
      this.render();
    }

    setMode(dialect, cardForm) {
      if (dialect === this.dialect && cardForm === this.cardForm) return;
      this.dialect = dialect;
      this.cardForm = cardForm;
      this.render();
    }

    setDiagnostics(list) { this.diagnostics = list || []; this.render(); }

    // The span a diagnostic marks: from its column to the end of the word there (0-based, end exclusive).
    markSpan(d, line) {
      if (!d.column) {
        const lead = line.length - line.trimStart().length;
        return [lead, Math.max(line.length, lead + 1)];
      }
      const a = d.column - 1;
      const m = /^[A-Za-z0-9_.]+/.exec(line.slice(a));
      return [a, a + Math.max(1, m ? m[0].length : 1)];
    }

    render() {
      const lines = this.text.value.split("\n");
      const ctx = { dialect: this.dialect, cardForm: this.cardForm, words: this.words, data: false };
      const byLine = new Map();
      for (const d of this.diagnostics) {
        if (!d.line || d.line > lines.length) continue;
        if (!byLine.has(d.line)) byLine.set(d.line, []);
        byLine.get(d.line).push(d);
      }
      const html = [];
      const gutter = [];
      lines.forEach((line, i) => {
        const n = i + 1;
        const cls = classify(line, ctx);
        const marks = (byLine.get(n) || []).map((d) => ({ d, span: this.markSpan(d, line) }));
        html.push(this.lineHtml(line, cls, marks, n));
        const here = byLine.get(n);
        const sev = here ? (here.some((d) => d.severity === "error") ? "error" : "warning") : "";
        gutter.push(`<div class="ln ${sev}" data-line="${n}">${sev ? '<span class="dot"></span>' : ""}${n}</div>`);
      });
      this.hl.innerHTML = html.join("\n") + "\n";
      this.gutter.innerHTML = gutter.join("");
      this.root.classList.toggle("card-form", this.cardForm);
      this.drawFields();
      this.sync();
    }

    lineHtml(line, cls, marks, n) {
      const width = Math.max(line.length, ...marks.map((m) => m.span[1]));
      const padded = line.padEnd(width, " ");
      const markAt = new Array(width).fill(-1);
      marks.forEach((m, k) => { for (let i = m.span[0]; i < m.span[1]; i++) if (markAt[i] < 0) markAt[i] = k; });
      let out = "";
      let i = 0;
      while (i < width) {
        const k = markAt[i];
        let j = i;
        while (j < width && markAt[j] === k) j++;
        let inner = "";
        let a = i;
        while (a < j) {
          let b = a;
          while (b < j && (cls[b] || "") === (cls[a] || "")) b++;
          const text = escapeHtml(padded.slice(a, b));
          inner += cls[a] ? `<span class="t-${cls[a]}">${text}</span>` : text;
          a = b;
        }
        if (k >= 0) {
          const d = marks[k].d;
          out += `<span class="mark ${d.severity}" data-line="${n}" data-column="${d.column}" data-code="${escapeHtml(d.code)}"` +
                 ` data-message="${escapeHtml(d.message)}" data-suggestion="${escapeHtml(d.suggestion || "")}">${inner}</span>`;
        } else out += inner;
        i = j;
      }
      return out;
    }

    drawFields() {
      if (!this.cardForm) { this.fields.innerHTML = ""; this.ruler.textContent = ""; return; }
      const cw = this.charWidth;
      const band = (a, b, cls) => `<div class="band ${cls}" style="left:${this.padLeft + (a - 1) * cw}px;width:${(b - a + 1) * cw}px"></div>`;
      this.fields.innerHTML = band(1, 8, "lcv") + band(10, 17, "name") + `<div class="guide" style="left:${this.padLeft + 18 * cw}px"></div>` +
        `<div class="guide end" style="left:${this.padLeft + 72 * cw}px"></div>`;
      this.ruler.innerHTML = `<span style="left:${this.padLeft}px">1 LCV</span><span style="left:${this.padLeft + 9 * cw}px">10 name</span>` +
        `<span style="left:${this.padLeft + 18 * cw}px">19 expression</span><span style="left:${this.padLeft + 72 * cw}px">73</span>`;
    }

    sync() {
      const x = this.text.scrollLeft, y = this.text.scrollTop;
      this.hl.style.transform = `translate(${-x}px, ${-y}px)`;
      this.fields.style.transform = `translateX(${-x}px)`;
      this.ruler.style.transform = `translateX(${-x}px)`;
      this.gutter.style.transform = `translateY(${-y}px)`;
    }

    key(e) {
      if (e.key !== "Tab" || e.shiftKey || e.ctrlKey || e.altKey || e.metaKey) return;
      e.preventDefault();
      const t = this.text, at = t.selectionStart;
      const column = at - t.value.lastIndexOf("\n", at - 1);  // 1-based column of the caret
      const stop = this.cardForm ? (CARD_STOPS.find((s) => s > column) || column + 1) : column + 2 - (column - 1) % 2;
      const spaces = " ".repeat(stop - column);
      if (!document.execCommand("insertText", false, spaces)) t.setRangeText(spaces, at, t.selectionEnd, "end");
    }

    // Row and column (1-based) under the mouse.
    at(e) {
      const box = this.text.getBoundingClientRect();
      const row = Math.floor((e.clientY - box.top - this.padTop + this.text.scrollTop) / this.lineHeight) + 1;
      const col = Math.floor((e.clientX - box.left - this.padLeft + this.text.scrollLeft) / this.charWidth) + 1;
      return { row, col };
    }

    hover(e) {
      const { row, col } = this.at(e);
      const line = this.text.value.split("\n")[row - 1];
      if (line === undefined) return this.hideTip();
      const hit = this.diagnostics.filter((d) => {
        if (d.line !== row) return false;
        const [a, b] = this.markSpan(d, line);
        return col - 1 >= a && col - 1 < b;
      });
      if (hit.length) this.showTip(hit, e); else this.hideTip();
    }

    hoverGutter(e) {
      const el = e.target.closest(".ln");
      const hit = el ? this.diagnostics.filter((d) => d.line === Number(el.dataset.line)) : [];
      if (hit.length) this.showTip(hit, e); else this.hideTip();
    }

    showTip(list, e) {
      this.tip.innerHTML = list.map((d) =>
        `<div class="${d.severity}"><b>${d.severity}</b> ${escapeHtml(d.message)}` +
        (d.suggestion ? `<div class="suggest">did you mean <code>${escapeHtml(d.suggestion)}</code>?</div>` : "") +
        d.notes.map((n) => `<div class="note">${escapeHtml(n)}</div>`).join("") + "</div>").join("");
      const box = this.root.getBoundingClientRect();
      this.tip.style.left = `${Math.min(e.clientX - box.left + 12, box.width - 320)}px`;
      this.tip.style.top = `${e.clientY - box.top + 16}px`;
      this.tip.hidden = false;
    }

    hideTip() { this.tip.hidden = true; }

    goTo(line, column) {
      const lines = this.text.value.split("\n");
      let at = 0;
      for (let i = 0; i < Math.min(line - 1, lines.length); i++) at += lines[i].length + 1;
      at += Math.max(0, (column || 1) - 1);
      this.text.focus();
      this.text.setSelectionRange(at, at);
      const top = (line - 1) * this.lineHeight;
      if (top < this.text.scrollTop || top > this.text.scrollTop + this.text.clientHeight - 3 * this.lineHeight)
        this.text.scrollTop = Math.max(0, top - this.text.clientHeight / 3);
      this.sync();
    }
  }

  return { Editor, escapeHtml };
})();

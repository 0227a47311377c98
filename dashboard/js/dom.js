// dom.js — the small DOM helpers both pages use.
export const $ = (id) => document.getElementById(id);

// Saves data (text or a Blob) as a file named name through a temporary link.
export function download(name, type, data) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(data instanceof Blob ? data : new Blob([data], { type }));
  a.download = name;
  document.body.append(a);
  a.click();
  setTimeout(() => {
    URL.revokeObjectURL(a.href);
    a.remove();
  }, 1000);
}
